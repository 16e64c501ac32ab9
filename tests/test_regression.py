"""Batch regression: every scenario, full length, against its committed baseline."""

import copy

import pytest

from puma_redundancy.analysis.regression import TOLERANCES, baseline_of, compare, load_baseline
from puma_redundancy.analysis.verdict import assess, failures
from puma_redundancy.app.scenarios import SCENARIOS, check_phenomenon, get_scenario
from puma_redundancy.app.scenarios.expected import allowed_failures


@pytest.mark.parametrize("name", SCENARIOS.names())
def test_scenario_matches_its_baseline(name, batch_docs):
    doc = batch_docs[name]
    assert "error" not in doc, doc.get("error")
    base = load_baseline(name)
    assert base is not None, f"no baseline for {name}: python scripts/run_batch.py --update-baselines {name}"
    problems = compare(base, doc)
    assert not problems, "\n".join(problems)


def _doc(**metrics):
    m = {k: None for k in TOLERANCES}
    m.update(status="ok", steps=4000, max_err_x_mm=0.005, max_err_z_mm=0.004, rms_err_mm=0.003,
             max_abs_tau_nm=[43.0, 6.0, 0.1], tau_saturated_steps=[0, 0, 100], contact_steps=0,
             q_limit_violation_rad=0.0, qdot_limit_violation_rad_s=0.0)
    m.update(metrics)
    return {"scenario": "x", "params": {"a": 1}, "metrics": m}


def test_compare_accepts_noise_and_flags_real_moves():
    base = baseline_of(_doc())
    assert compare(base, _doc(max_err_x_mm=0.005 * 1.04)) == []  # within 5 %
    assert compare(base, _doc(tau_saturated_steps=[0, 0, 104])) == []  # within 5 % of 100 steps
    moved = compare(base, _doc(max_err_x_mm=0.0056))
    assert len(moved) == 1 and moved[0].startswith("max_err_x_mm")
    assert compare(base, _doc(contact_steps=3))[0].startswith("contact_steps")  # 0 -> 3 > 2 steps
    assert compare(base, _doc(status="diverged at step 3"))[0].startswith("status")
    assert compare(base, _doc(min_clearance_mm=10.0))[0].startswith("min_clearance_mm")  # None -> value


def test_a_commanded_peak_beyond_the_limit_in_both_runs_is_left_to_its_saturation_count():
    base = baseline_of(_doc())  # joint 3 saturates (100 steps), joints 1 and 2 do not
    assert compare(base, _doc(max_abs_tau_nm=[43.0, 6.0, 70.0])) == []
    (moved,) = compare(base, _doc(max_abs_tau_nm=[50.0, 6.0, 70.0]))  # joint 1 within its limit
    assert moved.startswith("max_abs_tau_nm")
    moved = compare(base, _doc(max_abs_tau_nm=[43.0, 6.0, 70.0], tau_saturated_steps=[0, 0, 0]))
    assert [m.split(":")[0] for m in moved] == ["max_abs_tau_nm", "tau_saturated_steps"]


def test_compare_refuses_a_baseline_of_other_parameters():
    base = baseline_of(_doc())
    doc = copy.deepcopy(_doc())
    doc["params"]["a"] = 2
    (msg,) = compare(base, doc)
    assert "parameters changed" in msg and "--update-baselines x" in msg


def test_wall_time_is_never_compared():
    assert "wall_s" not in TOLERANCES and "steps_per_s" not in TOLERANCES


def test_computed_parameters_may_move_by_round_off_only():
    base = baseline_of(_doc())
    base["params"] = {"initial": {"q0_deg": [-30.0, 100.0, 12.345678901234]}, "resolver": "x", "n": 3}
    doc = copy.deepcopy(_doc())
    doc["params"] = copy.deepcopy(base["params"])
    doc["params"]["initial"]["q0_deg"][2] *= 1 + 1e-14  # round-off of a projected start
    assert compare(base, doc) == []
    for key, value in (("q0_deg", [-30.0, 100.0, 12.3457]), ("resolver", "y")):
        moved = copy.deepcopy(doc)
        if key == "q0_deg":
            moved["params"]["initial"]["q0_deg"] = value
        else:
            moved["params"][key] = value
        (msg,) = compare(base, moved)
        assert "parameters changed" in msg
    moved = copy.deepcopy(doc)
    moved["params"]["n"] = 3.0000001  # an int parameter changed into a float
    assert "parameters changed" in compare(base, moved)[0]


@pytest.mark.parametrize("name", SCENARIOS.names())
def test_every_scenario_keeps_its_claim_with_only_its_expected_failures(name, batch_docs):
    """The verdict of each full-length run: its key metric shown, every failure found one
    the scenario declares (app/scenarios/expected.py), and each declared kind really seen
    (a declaration that no longer happens is stale)."""
    doc = batch_docs[name]
    shown, text = check_phenomenon(get_scenario(name), doc["metrics"])
    verdict = assess(doc["metrics"], doc["params"], shown, text, allowed_failures(name))
    assert verdict.verdict == "claim holds", verdict.reasons
    assert set(allowed_failures(name)) <= set(failures(doc["metrics"], doc["params"])), name
