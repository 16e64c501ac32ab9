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
    out.write_text(f"old figures\n{bench.ANALYSIS_MARKER}\nthe written analysis\n", encoding="utf-8")
    assert bench.main(["transpose", "obstacle_task_priority", "qp_velocity", "--no-panda",
                       "--markdown", str(out)]) == 0
    text = out.read_text(encoding="utf-8")
    # the figures rewritten, the analysis below the marker kept
    assert "old figures" not in text and text.endswith(f"{bench.ANALYSIS_MARKER}\nthe written analysis\n")
    nominal = float(re.search(r"^\| \(floor: q̈ = 0\) \| pinv \| ([\d.]+) \|", text, re.M).group(1))
    peers = [float(m.group(1)) for m in re.finditer(r"^\| (?:mink|pink) \| ([\d.]+) \|$", text, re.M)]
    peer = min(peers) if peers else None  # the optional extra "bench" may not be installed
    row = re.compile(r"^\| `(\w+)` \| (\w+) \| ([\d.]+) \| ([\d.]+) \| ([\d.]+) \| ([\d.]+) \| ([\d.]+|–) "
                     r"\| ([^|]+) \| ([^|]+) \|$", re.M)
    rows = {m.group(1): m for m in row.finditer(text)}
    assert set(rows) == {"transpose", "obstacle_task_priority", "qp_velocity"}
    def rounding(a, b):  # |round(a/b, 2) − a'/b'| for a', b' rounded to 0.1 µs: at most this
        return 0.005 + 0.05 * (1 + a / b) / b + 1e-12

    for m in rows.values():  # the ratios and "met" say what the figures say
        floor, step, solve = float(m.group(3)), float(m.group(4)), float(m.group(6))
        assert abs(float(m.group(5)) - step / floor) <= rounding(step, floor)
        if peer is None:
            assert m.group(7) == "–" and "not installed" in text
            continue
        assert abs(float(m.group(7)) - solve / peer) <= rounding(solve, peer)
        if min(abs(step - 2 * floor), abs(solve - peer / 3)) > 0.2:  # the table's figures are rounded
            met = step <= 2 * floor and solve <= peer / 3
            assert (m.group(8).strip() == "yes") == met, m.group(0)
    assert nominal > 0  # the nominal floor is reported beside each row's own (timings are not compared)
    # the solver-steps column: a median for the QP (its run has active bounds), none for the transpose
    assert rows["transpose"].group(9).strip() == "–" and float(rows["qp_velocity"].group(9)) > 0
    assert "Panda" not in text
    assert "solve" in capsys.readouterr().out


def test_panda_pose_rows_run_each_resolver_on_its_own_scenario(bench):
    # the single-revolution scenario before the four-revolution drift one; a peer without the
    # obstacle its isolated solve_ik does not have; an obstacle-aware resolver with one
    assert bench.scenario_for("pinv", "panda") == ("panda_pose_pinv", [])
    assert bench.scenario_for("mink_ik", "panda") == ("panda_pose_pinv", ["resolver=mink_ik"])
    name, over = bench.scenario_for("obstacle_gradient_projection", "panda")
    assert name == "panda_pose_pinv" and any(o.startswith("obstacle=") for o in over)
    assert bench.scenario_for("qp_velocity", "puma") == ("qp_velocity_joint_limits", [])
    best = {}
    bench.measure_round(["pinv"], ["panda"], [], best)
    floor, rows, iks = bench.task_rows("panda", ["pinv"], best, [])
    (row,) = rows
    assert row[:2] == ("pinv", "panda_pose_pinv") and 0 < row[4] < row[3] and floor > 0
    assert iks == {"mink": None, "pink": None}


@pytest.mark.skipif(importlib.util.find_spec("mink") is None or importlib.util.find_spec("pink") is None,
                    reason="mink or pink not installed: pip install -e '.[peers]'")
def test_peers_solve_in_the_loop_beside_the_isolated_solve_ik(bench, tmp_path):
    out = tmp_path / "bench.md"
    assert bench.main(["mink_ik", "pink_ik", "--no-panda", "--markdown", str(out)]) == 0
    text = out.read_text(encoding="utf-8")
    isolated = {m.group(1): float(m.group(2)) for m in re.finditer(r"^\| (mink|pink) \| ([\d.]+) \|$", text, re.M)}
    in_loop = {m.group(1): float(m.group(2)) for m in
               re.finditer(r"^\| `(mink_ik|pink_ik)` \| pinv \| [\d.]+ \| [\d.]+ \| [\d.]+ \| ([\d.]+) \|", text, re.M)}
    assert set(isolated) == {"mink", "pink"} and set(in_loop) == {"mink_ik", "pink_ik"}
    side = re.findall(r"^\| puma \| `(\w+)` \| ([\d.]+) \| ([\d.]+) \| ([\d.]+) \|$", text, re.M)
    assert {s[0] for s in side} == {"mink_ik", "pink_ik"}
    for name, inside, outside, ratio in side:  # the side-by-side table repeats the two figures
        assert float(inside) == in_loop[name] and float(outside) == isolated[name[:4]]
        # the ratio is printed to 0.01 from the unrounded figures, the figures to 0.1 µs:
        # their ratio differs from it by at most 0.005 + 0.05 (1 + ratio) / (outside − 0.05)
        got = float(inside) / float(outside)
        assert abs(float(ratio) - got) <= 0.005 + 0.05 * (1 + got) / (float(outside) - 0.05) + 1e-12
    assert "(peer)" in text


@pytest.mark.parametrize("args, message", [(["no_such_resolver"], "no resolver matches no_such_resolver"),
                                           (["--repeat", "0"], "--repeat must be >= 1")])
def test_bad_input_exits_2_and_writes_nothing(bench, tmp_path, capsys, args, message):
    out = tmp_path / "bench.md"
    with pytest.raises(SystemExit) as exc:
        bench.main([*args, "--markdown", str(out)])
    assert exc.value.code == 2 and message in capsys.readouterr().err
    assert not out.exists()
