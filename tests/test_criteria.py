"""Every registered criterion: gradient and Hessian against central finite differences
with respect to its variable (q or q̇), at random states of the planar PUMA."""

from __future__ import annotations

import numpy as np
import pytest

from puma_redundancy.criteria import CRITERIA, Criterion, make_criterion
from puma_redundancy.robot.model import RobotModel

#: Random states per criterion.
N_STATES = 10
#: Central-difference step [rad or rad/s]: truncation ~h², round-off ~ε/h, balanced
#: near ε^(1/3) ≈ 6e-6.
H = 1e-6
#: Allowed error relative to the size of the checked derivative (or 1 if smaller).
FD_TOL = 1e-6


def _close(analytic, numeric, what):
    analytic, numeric = np.asarray(analytic, dtype=float), np.asarray(numeric, dtype=float)
    assert analytic.shape == numeric.shape, f"{what}: shape {analytic.shape} != {numeric.shape}"
    scale = max(1.0, np.abs(numeric).max())
    err = np.abs(analytic - numeric).max() / scale
    assert err <= FD_TOL, (f"{what}: relative error {err:.3g} > {FD_TOL}\n"
                           f"analytic {analytic}\nnumeric  {numeric}")


@pytest.fixture(scope="module")
def model():
    return RobotModel.planar_puma()


def test_registry_is_not_empty():
    assert {"joint_velocity_norm", "joint_position_norm"} <= set(CRITERIA.names())


@pytest.mark.parametrize("name", CRITERIA.names())
def test_derivatives_against_finite_differences(name, model, rng, sample_state, fd):
    crit = make_criterion(name, model)
    assert isinstance(crit, Criterion)
    assert crit.variable in ("q", "dq"), f"{name}: variable must be 'q' or 'dq', got {crit.variable!r}"
    for _ in range(N_STATES):
        q, dq = sample_state(model, rng)
        if crit.variable == "q":
            at, value, grad = q, (lambda v: crit.value(v, dq)), (lambda v: crit.gradient(v, dq))
        else:
            at, value, grad = dq, (lambda v: crit.value(q, v)), (lambda v: crit.gradient(q, v))
        hess = np.asarray(crit.hessian(q, dq), dtype=float)
        assert np.isfinite(value(at)), f"{name}: h = {value(at)} at q = {q}, dq = {dq}"
        _close(grad(at), fd(lambda v: np.array(value(v)), at, H), f"{name} gradient")
        _close(hess, fd(grad, at, H), f"{name} Hessian")
        np.testing.assert_allclose(hess, hess.T, rtol=0, atol=1e-12 * max(1.0, np.abs(hess).max()))


@pytest.mark.parametrize("name", CRITERIA.names())
def test_other_variable_does_not_matter(name, model, rng, sample_state):
    """A criterion of q ignores q̇ and vice versa (the resolvers rely on it)."""
    crit = make_criterion(name, model)
    (q, dq), (q2, dq2) = sample_state(model, rng), sample_state(model, rng)
    if crit.variable == "q":
        a, b = (q, dq), (q, dq2)
    else:
        a, b = (q, dq), (q2, dq)
    assert crit.value(*a) == crit.value(*b)
    np.testing.assert_array_equal(crit.gradient(*a), crit.gradient(*b))


def test_unknown_criterion_lists_the_valid_names(model):
    from puma_redundancy.errors import UnknownName

    with pytest.raises(UnknownName) as exc:
        make_criterion("no_such_criterion", model)
    msg = str(exc.value)
    assert "no_such_criterion" in msg
    assert all(n in msg for n in CRITERIA.names())


@pytest.mark.parametrize("name", CRITERIA.names())
def test_hessian_rate_against_finite_differences(name, model, rng, sample_state, fd):
    """hessian_rate(q, q̇, v) = d/ds Hess h at s = 0, the variable moved by s v: against a
    central difference of the Hessian along v (the default implementation is one too, with
    another step; the closed-form overrides are checked here)."""
    crit = make_criterion(name, model)
    for _ in range(N_STATES):
        q, dq = sample_state(model, rng)
        v = rng.normal(size=len(q))
        if crit.variable == "q":
            at, hess = q, (lambda x: np.asarray(crit.hessian(x, dq), dtype=float))
        else:
            at, hess = dq, (lambda x: np.asarray(crit.hessian(q, x), dtype=float))
        numeric = fd(lambda s: hess(at + s[0] * v), np.zeros(1), H)[..., 0]
        _close(crit.hessian_rate(q, dq, v), numeric, f"{name} Hessian rate")
    np.testing.assert_array_equal(crit.hessian_rate(q, dq, np.zeros(len(q))), 0.0)


@pytest.mark.parametrize("name", CRITERIA.names())
def test_float_derivatives_are_the_array_methods(name, model, rng, sample_state):
    """float_derivatives (the planar extended Jacobian's one call per step) gives value,
    gradient, Hessian and Hessian rate of the array methods, to round-off."""
    crit = make_criterion(name, model)
    if type(crit).float_derivatives is Criterion.float_derivatives:
        pytest.skip("the base class's default, which is the array methods converted")
    for _ in range(N_STATES):
        q, dq = sample_state(model, rng)
        v = rng.normal(size=len(q))
        h, grad, hess, rate = crit.float_derivatives(q, dq, v)
        assert isinstance(h, float) and all(isinstance(x, float) for x in grad)
        assert h == pytest.approx(crit.value(q, dq), rel=1e-14)
        for got, ref in ((grad, crit.gradient(q, dq)), (hess, crit.hessian(q, dq)),
                         (rate, crit.hessian_rate(q, dq, v))):
            ref = np.asarray(ref, dtype=float)
            np.testing.assert_allclose(np.array(got), ref, rtol=0, atol=1e-13 * max(1.0, np.abs(ref).max()))


@pytest.mark.parametrize("name", CRITERIA.names())
def test_value_and_gradient_is_value_and_gradient(name, model, rng, sample_state):
    """value_and_gradient (what the gradient-projection resolvers call every step, written
    out per joint where that is cheaper) gives value and gradient, to round-off."""
    crit = make_criterion(name, model)
    if type(crit).value_and_gradient is Criterion.value_and_gradient:
        pytest.skip("the base class's default, which calls value and gradient")
    for _ in range(N_STATES):
        q, dq = sample_state(model, rng)
        h, grad = crit.value_and_gradient(q, dq)
        assert h == pytest.approx(crit.value(q, dq), rel=1e-14)
        ref = np.asarray(crit.gradient(q, dq), dtype=float)
        np.testing.assert_allclose(grad, ref, rtol=0, atol=1e-13 * max(1.0, np.abs(ref).max()))


@pytest.mark.parametrize("name", CRITERIA.names())
def test_value_and_gradient_list_is_value_and_gradient_at(name, model, rng, sample_state):
    """The float-list form (dynamic α's, from kin) gives the array methods' value and
    gradient at kin's state."""
    crit = make_criterion(name, model)
    for _ in range(N_STATES):
        kin = model.compute(*sample_state(model, rng))
        h, grad = crit.value_and_gradient_list(kin)
        h_ref, grad_ref = crit.value(kin.q, kin.dq), np.asarray(crit.gradient(kin.q, kin.dq), dtype=float)
        assert isinstance(grad, list) and all(isinstance(x, float) for x in grad)
        assert h == pytest.approx(h_ref, rel=1e-14)
        np.testing.assert_allclose(grad, grad_ref, rtol=0, atol=1e-14 * max(1.0, np.abs(grad_ref).max()))


def test_memo_keeps_one_result_per_q():
    """QMemo: a result put again for the same q replaces the old one (no stale duplicate
    taking a slot), the newest MEMO_SIZE distinct q are kept, older ones dropped."""
    from puma_redundancy.criteria.base import MEMO_SIZE, QMemo

    memo = QMemo()
    keys = [QMemo.key(np.full(3, float(i))) for i in range(MEMO_SIZE)]
    for i, k in enumerate(keys):
        memo.put(k, i)
    memo.put(keys[-1], "again")  # the newest q again, e.g. now with its Hessian
    assert memo.get(keys[-1]) == "again"
    assert all(memo.get(k) == i for i, k in enumerate(keys[:-1]))  # none pushed out
    memo.put(QMemo.key(np.full(3, -1.0)), "new")
    assert memo.get(keys[0]) is None and memo.get(keys[-1]) == "again"  # the oldest goes
