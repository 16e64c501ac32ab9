"""scripts/benchmark.py: what it prints and writes (never the figures themselves: timings
are not asserted, the machines are shared)."""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "benchmark.py"


@pytest.fixture(scope="module")
def bench():
    spec = importlib.util.spec_from_file_location("benchmark_script", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_markdown_table_has_one_row_per_resolver_with_its_target(bench, tmp_path, capsys):
    out = tmp_path / "bench.md"
    assert bench.main(["transpose", "qp_velocity", "--markdown", str(out)]) == 0
    text = out.read_text(encoding="utf-8")
    rows = {m.group(1): m for m in re.finditer(r"^\| `(\w+)` \| (\w+) \| ([\d.]+) \| (\d+) \| (yes|no) \|", text, re.M)}
    assert set(rows) == {"transpose", "qp_velocity"}
    assert rows["transpose"].group(4) == "15" and rows["qp_velocity"].group(4) == "25"
    for m in rows.values():  # "met" says what the figures say
        assert (m.group(5) == "yes") == (float(m.group(3)) <= float(m.group(4)))
    assert "(floor: q̈ = 0)" in text and "mink" in text and "pink" in text
    # the solver-steps column: a median for the QP (its run has active bounds), none for the transpose
    solver = {m.group(1): m.group(2) for m in re.finditer(r"^\| `(\w+)` \|.*\| ([^|]+) \|$", text, re.M)}
    assert solver["transpose"] == "–" and float(solver["qp_velocity"]) > 0
    assert "solve" in capsys.readouterr().out


@pytest.mark.parametrize("args, message", [(["no_such_resolver"], "no resolver matches no_such_resolver"),
                                           (["--repeat", "0"], "--repeat must be >= 1")])
def test_bad_input_exits_2_and_writes_nothing(bench, tmp_path, capsys, args, message):
    out = tmp_path / "bench.md"
    with pytest.raises(SystemExit) as exc:
        bench.main([*args, "--markdown", str(out)])
    assert exc.value.code == 2 and message in capsys.readouterr().err
    assert not out.exists()
