"""RobotModel's kinematics and dynamics, and the Jacobian's derivatives, against finite
differences and closed forms, on the planar PUMA and on the Panda (any n), and for every
task kind (planar, position, pose, position + tool axis)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from puma_redundancy.robot import puma560 as P
from puma_redundancy.numerics.kinematic_derivatives import (chain_accelerations, chain_contraction, chain_inputs,
                                                             jacobian_derivatives)
from puma_redundancy.robot.model import URDF_PATH

#: Random configurations per check.
N_STATES = 20
#: Central-difference step [rad]: truncation ~h² ≈ 1e-12, round-off ~ε/h ≈ 1e-10.
H = 1e-6
#: Tolerance of a central difference with that step, relative to the checked quantity's
#: size (the round-off term dominates).
FD_TOL = 1e-7


def _rel_err(a, b):
    return np.abs(np.asarray(a) - np.asarray(b)).max() / np.abs(b).max()


def _close(analytic, numeric, what):
    scale = max(1.0, np.abs(numeric).max())
    err = np.abs(analytic - numeric).max() / scale
    assert err <= FD_TOL, f"{what}: relative error {err:.3g} > {FD_TOL}"


def test_tool_position_matches_closed_form(puma, rng):
    """The thesis's forward model (A.2), with this project's L and DH lengths."""
    for _ in range(N_STATES):
        q1, q2, q3 = q = rng.uniform(P.Q_MIN, P.Q_MAX)
        a2, a3, d4, L = P.A2, P.A3, P.D4, P.TOOL_LENGTH
        x = a2 * np.cos(q1) + a3 * np.cos(q1 + q2) + d4 * np.sin(q1 + q2) + L * np.sin(q1 + q2 + q3)
        z = -a2 * np.sin(q1) - a3 * np.sin(q1 + q2) + d4 * np.cos(q1 + q2) + L * np.cos(q1 + q2 + q3)
        np.testing.assert_allclose(puma.task_coordinates(q), [x, z], rtol=0, atol=1e-12)


def test_jacobian_is_derivative_of_tool_position(task_robot, rng, sample_state, fd):
    for _ in range(N_STATES):
        q, _ = sample_state(task_robot, rng)
        _close(task_robot.jacobian(q), fd(task_robot.task_coordinates, q, H), "J")


def test_dJdq_is_time_derivative_of_J_along_dq(task_robot, rng, sample_state, fd):
    for _ in range(N_STATES):
        q, dq = sample_state(task_robot, rng)
        # d/dt [J(q + t q̇) q̇] at t = 0
        numeric = fd(lambda t: task_robot.jacobian(q + t[0] * dq) @ dq, np.zeros(1), H)[:, 0]
        _close(task_robot.compute(q, dq).dJdq, numeric, "J̇q̇")


def test_jacobian_hessian_is_derivative_of_J(task_robot, rng, sample_state, fd):
    for _ in range(N_STATES):
        q, _ = sample_state(task_robot, rng)
        H_analytic = jacobian_derivatives(task_robot, q, order=1).H
        assert H_analytic.shape == (task_robot.m, task_robot.nq, task_robot.nq)
        _close(H_analytic, fd(task_robot.jacobian, q, H), "∂J/∂q")


def test_jacobian_derivatives_against_finite_differences(task_robot, rng, sample_state, fd):
    """J and ∂J/∂q equal the model's; ∂²J/∂q² equals the central difference of ∂J/∂q and
    its rate along v the central difference of ∂²J/∂q² along v (also on the Panda, whose
    axes are not parallel, so the turning axes are exercised); lower orders give the same
    J, H and T and leave out the rest."""
    for _ in range(5):
        q, _ = sample_state(task_robot, rng)
        v = rng.normal(size=task_robot.nq)
        d = jacobian_derivatives(task_robot, q, along=v)
        np.testing.assert_allclose(d.J, task_robot.jacobian(q), rtol=0, atol=1e-14)
        np.testing.assert_allclose(d.H, jacobian_derivatives(task_robot, q, order=1).H, rtol=0, atol=1e-14)
        assert _rel_err(d.T, fd(lambda p: jacobian_derivatives(task_robot, p, order=1).H, q, H)) < 1e-8
        T_of = lambda s: jacobian_derivatives(task_robot, q + s[0] * v).T
        assert _rel_err(d.T_rate, fd(T_of, np.zeros(1), H)[..., 0]) < 1e-8
        first, second = jacobian_derivatives(task_robot, q, order=1), jacobian_derivatives(task_robot, q)
        assert first.T is None and first.T_rate is None and second.T_rate is None
        np.testing.assert_array_equal(first.H, d.H)
        np.testing.assert_array_equal(second.T, d.T)


def test_jacobian_rates_along_a_direction(task_robot, rng, sample_state, fd):
    """chain_accelerations: J̇ = ∂J[v] and J̈ = ∂²J[v, v] equal the contractions of ∂J/∂q and
    ∂²J/∂q² along v, and the first and second central differences of J(q + t v) in t."""
    for _ in range(5):
        q, _ = sample_state(task_robot, rng)
        v = rng.normal(size=task_robot.nq)
        d = jacobian_derivatives(task_robot, q)
        J_dot, J_ddot = chain_accelerations(*chain_inputs(task_robot, q), v)
        np.testing.assert_allclose(J_dot, d.H @ v, rtol=0, atol=1e-13 * np.abs(d.H).max())
        np.testing.assert_allclose(J_ddot, np.einsum("aikl,k,l->ai", d.T, v, v), rtol=0,
                                   atol=1e-13 * np.abs(d.T).max() * (v @ v))
        J_of = lambda t: task_robot.jacobian(q + t[0] * v)
        _close(J_dot, fd(J_of, np.zeros(1), H)[..., 0], "J̇")
        h2 = 1e-4  # second difference: truncation ~h² ≈ 1e-8, round-off ~ε/h² ≈ 2e-8
        _close(J_ddot, (J_of([h2]) - 2 * J_of([0.0]) + J_of([-h2])) / h2**2, "J̈")


def test_compute_is_consistent_with_the_single_calls(task_robot, rng, sample_state):
    q, dq = sample_state(task_robot, rng)
    kin = task_robot.compute(q, dq)
    np.testing.assert_array_equal(kin.x, task_robot.task_coordinates(q))
    np.testing.assert_allclose(kin.J, task_robot.jacobian(q), rtol=0, atol=1e-14)
    np.testing.assert_allclose(kin.dx, task_robot.jacobian(q) @ dq, rtol=0, atol=1e-14)
    assert kin.M.shape == (task_robot.nq, task_robot.nq) and kin.nle.shape == (task_robot.nq,)
    # the chain kernel's inputs taken from the state equal those of their own Pinocchio call
    from_state = chain_inputs(task_robot, q, kin)
    assert from_state[0] is kin.frame_jacobian
    for a, b in zip(from_state, chain_inputs(task_robot, q)):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-14)


def test_mass_matrix_symmetric_positive_definite(robot, rng, sample_state):
    for _ in range(N_STATES):
        q, dq = sample_state(robot, rng)
        M = robot.compute(q, dq).M
        np.testing.assert_array_equal(M, M.T)
        assert np.linalg.eigvalsh(M).min() > 0


def test_mass_matrix_includes_armature(puma, rng):
    bare = pin.buildModelFromUrdf(str(URDF_PATH))  # no armature: the URDF has no field for it
    data = bare.createData()
    for _ in range(5):
        q = rng.uniform(P.Q_MIN, P.Q_MAX)
        M0 = pin.crba(bare, data, q)
        M0 = np.triu(M0) + np.triu(M0, 1).T
        M = puma.compute(q, np.zeros(3)).M
        np.testing.assert_allclose(M - M0, np.diag(P.ARMATURE), rtol=0, atol=1e-12)


def test_gravity_is_gradient_of_potential_energy(robot, rng, sample_state, fd):
    """nle(q, 0) = ∂V/∂q, V the potential energy (an independent Pinocchio algorithm)."""
    model, data = robot.model, robot.model.createData()
    for _ in range(5):
        q, _ = sample_state(robot, rng)
        numeric = fd(lambda qq: pin.computePotentialEnergy(model, data, qq), q, H)
        _close(robot.compute(q, np.zeros(robot.nq)).nle, numeric, "gravity")


@pytest.mark.parametrize("mass", [0.0, 27.0])
def test_payload_is_a_point_mass_at_the_tool(puma, rng, mass):
    """Adding m at the tool adds m JᵀJ (full 3-D translation Jacobian) to M."""
    q = rng.uniform(P.Q_MIN, P.Q_MAX)
    M_before = puma.compute(q, np.zeros(3)).M
    puma.set_payload(mass)
    J3 = pin.computeFrameJacobian(puma.model, puma.data, q, puma.frame_id, pin.LOCAL_WORLD_ALIGNED)[:3]
    M_after = puma.compute(q, np.zeros(3)).M
    np.testing.assert_allclose(M_after - M_before, mass * J3.T @ J3, rtol=0, atol=1e-10)
    assert puma.payload_mass == mass
    with pytest.raises(ValueError, match="payload mass must be >= 0"):
        puma.set_payload(-1.0)


#: Levi-Civita symbol: (a × b)_i = ε_ijk a_j b_k.
LEVI_CIVITA = np.zeros((3, 3, 3))
LEVI_CIVITA[0, 1, 2] = LEVI_CIVITA[1, 2, 0] = LEVI_CIVITA[2, 0, 1] = 1.0
LEVI_CIVITA[0, 2, 1] = LEVI_CIVITA[2, 1, 0] = LEVI_CIVITA[1, 0, 2] = -1.0


def _numpy_chain_derivatives(w, Jv, rows, along):
    """The reference of the compiled kernel: the nested cross products of the module doc
    broadcast over the sorted index grids with the Levi-Civita symbol, in numpy."""
    n = w.shape[1]

    def sorted_grid(count):
        return tuple(np.sort(np.indices((n,) * count), axis=0))

    def turned(eps, Y):  # ω_a × Y for every axis ω_a: (rows of eps, n, ...)
        return (w.T @ (eps @ Y.reshape(3, -1))).reshape((len(eps), n) + Y.shape[1:])

    X2 = turned(LEVI_CIVITA, Jv)
    X3 = turned(LEVI_CIVITA, X2)
    X4 = turned(LEVI_CIVITA[rows], X3)
    return (X2[(rows[:, None, None],) + sorted_grid(2)], X3[(rows[:, None, None, None],) + sorted_grid(3)],
            X4[(slice(None),) + sorted_grid(4)] @ along)


def test_compiled_chain_derivatives_equal_the_numpy_reference(robot, rng, sample_state):
    for _ in range(3):
        q, _ = sample_state(robot, rng)
        v = rng.normal(size=robot.nq)
        d = jacobian_derivatives(robot, q, along=v)
        J6 = pin.computeFrameJacobian(robot.model, robot.data, q, robot.frame_id,
                                      pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        H, T, T_rate = _numpy_chain_derivatives(J6[3:], J6[:3], np.array(robot.task_axes), v)
        for name, got, want in (("H", d.H, H), ("T", d.T, T), ("T_rate", d.T_rate, T_rate)):
            np.testing.assert_allclose(got, want, rtol=1e-13, atol=1e-13, err_msg=name)


def test_chain_contraction_is_the_contracted_jacobian_derivative(task_robot, rng, sample_state, fd):
    """chain_contraction(G) = Σ G ∂J/∂q_k against the kinematic Hessian H and against the
    central difference of ⟨G, J(q)⟩, for every task kind and several matrices G at once."""
    for _ in range(5):
        q, _ = sample_state(task_robot, rng)
        G = rng.normal(size=(3, task_robot.m, task_robot.nq))
        got = chain_contraction(*chain_inputs(task_robot, q), G)
        want = np.einsum("ari,rik->ak", G, jacobian_derivatives(task_robot, q, order=1).H)
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-13 * np.abs(want).max())
        numeric = fd(lambda u: np.einsum("ari,ri->a", G, task_robot.jacobian(u)), q, H)
        _close(got, numeric, "contraction")


def test_pose_coordinates_are_the_rotation_from_the_reference(panda_pose, rng, panda_q0):
    """o = sin θ û for the world rotation (θ, û) from the held orientation to the tool's
    (Pinocchio's log3), and ∂o/∂q equals the angular Jacobian at the reference."""
    p_ref, R_ref = panda_pose.frame_pose(panda_q0)
    np.testing.assert_allclose(panda_pose.task_coordinates(panda_q0)[3:], 0.0, atol=1e-15)
    J6 = pin.computeFrameJacobian(panda_pose.model, panda_pose.data, panda_q0, panda_pose.frame_id,
                                  pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
    np.testing.assert_allclose(panda_pose.jacobian(panda_q0)[3:], J6[3:], rtol=0, atol=1e-14)
    for _ in range(5):
        q = panda_q0 + rng.normal(scale=0.2, size=7)
        p, R = panda_pose.frame_pose(q)
        w = pin.log3(R @ R_ref.T)
        theta = np.linalg.norm(w)
        x = panda_pose.task_coordinates(q)
        np.testing.assert_allclose(x[:3], p, rtol=0, atol=1e-15)
        np.testing.assert_allclose(x[3:], np.sin(theta) * w / theta, rtol=0, atol=1e-14)
        np.testing.assert_allclose(panda_pose.task.orientation_error(x, np.zeros(6)), theta, rtol=1e-12)


def test_axis_coordinates_are_the_tilt_of_the_tool_axis(ur5_axis, rng):
    """t = Uᵀ(a_ref × a): its norm is sin of the angle between the tool's z axis and its
    held direction; a rotation about the axis itself leaves t unchanged."""
    from conftest import UR5_Q0

    q0 = np.array(UR5_Q0)
    a_ref = ur5_axis.frame_pose(q0)[1][:, 2]
    for _ in range(5):
        q = q0 + rng.normal(scale=0.2, size=6)
        a = ur5_axis.frame_pose(q)[1][:, 2]
        t = ur5_axis.task_coordinates(q)[3:]
        np.testing.assert_allclose(np.linalg.norm(t), np.linalg.norm(np.cross(a_ref, a)), rtol=1e-12)
    spun = q0.copy()
    spun[5] += 0.7  # the UR5's last joint turns the tool about its own z axis
    # to the URDF's rounding of the tool frame's rpy (π/2 written with 10 digits)
    np.testing.assert_allclose(ur5_axis.task_coordinates(spun)[3:], 0.0, atol=1e-10)
