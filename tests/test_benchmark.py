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


def test_markdown_table_has_one_row_per_resolver_with_its_ratios(bench, tmp_path, capsys):
    out = tmp_path / "bench.md"
    assert bench.main(["transpose", "obstacle_task_priority", "qp_velocity", "--no-panda",
                       "--markdown", str(out)]) == 0
    text = out.read_text(encoding="utf-8")
    nominal = float(re.search(r"^\| \(floor: q̈ = 0\) \| pinv \| ([\d.]+) \|", text, re.M).group(1))
    peers = [float(m.group(1)) for m in re.finditer(r"^\| (?:mink|pink) \| ([\d.]+) \|$", text, re.M)]
    peer = min(peers) if peers else None  # the optional extra "bench" may not be installed
    row = re.compile(r"^\| `(\w+)` \| (\w+) \| ([\d.]+) \| ([\d.]+) \| ([\d.]+) \| ([\d.]+) \| ([\d.]+|–) "
                     r"\| ([^|]+) \| ([^|]+) \|$", re.M)
    rows = {m.group(1): m for m in row.finditer(text)}
    assert set(rows) == {"transpose", "obstacle_task_priority", "qp_velocity"}
    for m in rows.values():  # the ratios and "met" say what the figures say
        floor, step, solve = float(m.group(3)), float(m.group(4)), float(m.group(6))
        assert abs(float(m.group(5)) - step / floor) <= 0.006
        if peer is None:
            assert m.group(7) == "–" and "not installed" in text
            continue
        assert abs(float(m.group(7)) - solve / peer) <= 0.006
        if min(abs(step - 2 * floor), abs(solve - peer / 3)) > 0.2:  # the table's figures are rounded
            met = step <= 2 * floor and solve <= peer / 3
            assert (m.group(8).strip() == "yes") == met, m.group(0)
    assert nominal > 0  # the nominal floor is reported beside each row's own (timings are not compared)
    # the solver-steps column: a median for the QP (its run has active bounds), none for the transpose
    assert rows["transpose"].group(9).strip() == "–" and float(rows["qp_velocity"].group(9)) > 0
    assert "Panda" not in text
    assert "solve" in capsys.readouterr().out


def test_panda_rows_time_a_resolver_or_say_why_it_does_not_apply(bench):
    model = bench.panda_model()
    rows = bench.panda_rows(["pinv", "extended_jacobian_minors"], model)
    step, solve = rows["pinv"]
    assert 0 < solve < step
    assert "n = m + 1" in rows["extended_jacobian_minors"]


@pytest.mark.parametrize("args, message", [(["no_such_resolver"], "no resolver matches no_such_resolver"),
                                           (["--repeat", "0"], "--repeat must be >= 1")])
def test_bad_input_exits_2_and_writes_nothing(bench, tmp_path, capsys, args, message):
    out = tmp_path / "bench.md"
    with pytest.raises(SystemExit) as exc:
        bench.main([*args, "--markdown", str(out)])
    assert exc.value.code == 2 and message in capsys.readouterr().err
    assert not out.exists()
