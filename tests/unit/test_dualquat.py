"""Dual-quaternion algebra against Pinocchio as the oracle (DESIGN.md §3, §7; issue 2)."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from dq_taskspace import DualQuaternion, InvalidPose
from dq_taskspace.geometry import dualquat as dq

TOL = 1e-9

# --------------------------------------------------------------------------------------------
# Strategies: poses with rotations drawn uniformly, near identity, and near π.
# --------------------------------------------------------------------------------------------

unit3 = st.tuples(*[st.floats(-1, 1)] * 3).filter(lambda v: np.linalg.norm(v) > 1e-3)
angle = st.one_of(
    st.floats(0.0, math.pi),
    st.floats(0.0, 1e-6),  # near identity
    st.floats(math.pi - 1e-6, math.pi),  # near π
    st.sampled_from([0.0, 1e-12, 1e-8, math.pi]),
)
translation = st.tuples(*[st.floats(-2, 2)] * 3)


@st.composite
def se3s(draw) -> pin.SE3:
    axis = np.array(draw(unit3))
    axis /= np.linalg.norm(axis)
    rot = pin.exp3(draw(angle) * axis)
    return pin.SE3(rot, np.array(draw(translation)))


twists = st.tuples(*[st.floats(-3, 3)] * 6).map(np.array)


def motion(tw: np.ndarray) -> pin.Motion:
    """Paper order [ω, v] -> Pinocchio Motion(linear, angular)."""
    return pin.Motion(tw[3:], tw[:3])


def paper_order(m: pin.Motion) -> np.ndarray:
    return np.r_[m.angular, m.linear]


def same_pose(a: np.ndarray, b: np.ndarray, tol: float = TOL) -> bool:
    """Double-cover-aware comparison of dual quaternions."""
    return min(np.abs(a - b).max(), np.abs(a + b).max()) <= tol


# --------------------------------------------------------------------------------------------
# Properties with Pinocchio as the oracle
# --------------------------------------------------------------------------------------------


@given(se3s(), se3s())
def test_product_is_se3_composition(A, B):
    c = dq.dq_mul(dq.dq_from_se3(A), dq.dq_from_se3(B))
    np.testing.assert_allclose(dq.dq_to_se3(c).homogeneous, (A * B).homogeneous, atol=TOL)


@given(se3s())
def test_se3_round_trip_and_parts(T):
    x = DualQuaternion.from_se3(T)
    assert x.is_unit(1e-12)
    np.testing.assert_allclose(x.to_se3().homogeneous, T.homogeneous, atol=TOL)
    np.testing.assert_allclose(x.translation(), T.translation, atol=TOL)
    np.testing.assert_allclose(dq.quat_to_matrix(x.rotation()), T.rotation, atol=TOL)
    # body-frame translation of eq. (9): p = Rᵀ t
    np.testing.assert_allclose(x.translation_body(), T.rotation.T @ T.translation, atol=TOL)


@given(se3s())
def test_xyzquat_matches_pinocchio(T):
    xyzquat = pin.SE3ToXYZQUAT(T)
    x = dq.dq_from_xyzquat(xyzquat)
    assert same_pose(x, dq.dq_from_se3(T))
    assert same_pose(
        dq.dq_from_xyzquat(dq.dq_to_xyzquat(x)), x
    )  # round trip (same sign convention)
    np.testing.assert_allclose(
        pin.XYZQUATToSE3(dq.dq_to_xyzquat(x)).homogeneous, T.homogeneous, atol=TOL
    )


def _rot_z_sin(s: float) -> pin.SE3:
    """A rotation about z whose matrix has ``s`` off the diagonal (s ~ 1e-308: near identity)."""
    R = np.eye(3)
    R[0, 1], R[1, 0] = -s, s
    return pin.SE3(R, np.zeros(3))


@given(se3s(), st.booleans())
@example(_rot_z_sin(2.22507386e-308), True)  # hypothesis found it: atan2(s, w)/s overflowed
def test_exp_log_round_trip(T, flip):
    """exp(log x) = x exactly (not only up to sign), except at −Ô whose log the paper defines
    as 0 (exp gives +Ô, the same pose)."""
    x = dq.dq_from_se3(T) * (-1.0 if flip else 1.0)
    y = DualQuaternion(x)
    assert DualQuaternion.exp(y.log()).equivalent(y, 1e-8)
    if np.linalg.norm(x[1:4]) > 0.0 or x[0] > 0.0:
        np.testing.assert_allclose(dq.dq_exp(dq.dq_log(x)), x, atol=1e-8)


@given(se3s(), twists)
def test_ad_is_se3_action(T, tw):
    np.testing.assert_allclose(
        dq.dq_ad(dq.dq_from_se3(T), tw), paper_order(T.act(motion(tw))), atol=1e-8
    )


@given(se3s())
def test_log_rotation_part_is_half_log3(T):
    x = dq.dq_from_se3(T)  # scalar part ≥ 0: φ ∈ [0, π]
    lg = dq.dq_log(x)
    np.testing.assert_allclose(lg[:3], 0.5 * pin.log3(T.rotation), atol=1e-7)
    np.testing.assert_allclose(lg[3:], 0.5 * (T.rotation.T @ T.translation), atol=TOL)


@given(se3s(), twists)
def test_twist_from_pose_derivative(T, tw):
    """Eq. (11): the body twist of a finite-difference pose derivative is the twist that moved
    the pose (perturbation on the manifold through pin.exp6)."""
    h = 1e-6
    x = dq.dq_from_se3(T)
    xp = dq.dq_from_se3(T * pin.exp6(motion(tw) * h))
    xm = dq.dq_from_se3(T * pin.exp6(motion(tw) * -h))
    xp = xp if np.dot(xp, x) > 0 else -xp  # same sheet of the double cover
    xm = xm if np.dot(xm, x) > 0 else -xm
    xdot = (xp - xm) / (2 * h)
    np.testing.assert_allclose(dq.twist_from_derivative(x, xdot), tw, atol=1e-6)
    # eq. (10) is the inverse map
    np.testing.assert_allclose(dq.derivative_from_twist(x, tw), xdot, atol=1e-6)


@given(twists)
def test_exp_screw_and_log_screw_match_pinocchio(tw):
    T = pin.exp6(motion(tw))
    x = dq.dq_exp_screw(tw)
    np.testing.assert_allclose(dq.dq_to_se3(x).homogeneous, T.homogeneous, atol=1e-9)
    if np.linalg.norm(tw[:3]) < math.pi - 1e-3:  # log6 is the inverse inside the cut locus
        np.testing.assert_allclose(dq.dq_log_screw(x), paper_order(pin.log6(T)), atol=1e-8)
        np.testing.assert_allclose(dq.dq_log_screw(-x), paper_order(pin.log6(T)), atol=1e-8)


@given(twists, twists)
def test_dual_cross_is_motion_cross(a, b):
    np.testing.assert_allclose(
        dq.dual_cross(a, b), paper_order(motion(a).cross(motion(b))), atol=1e-9
    )


def test_special_dot_is_eq6():
    k = np.array([1.0, 2, 3, 4, 5, 6])
    v = np.array([1.0, -1, 2, 0.5, 0, -2])
    np.testing.assert_allclose(dq.special_dot(k, v), [1 - 2 + 6, 2 + 0 - 12])


@given(se3s(), se3s())
def test_error_matches_eq18(A, B):
    """ê = x1* x2 has q_e = q1* q2 and p_e = p2 − Ad_{q_e*} p1 (body-frame translations)."""
    x1, x2 = dq.dq_from_se3(A), dq.dq_from_se3(B)
    e = dq.dq_error(x1, x2)
    qe = dq.quat_mul(dq.quat_conj(x1[:4]), x2[:4])
    np.testing.assert_allclose(e[:4], qe, atol=TOL)
    p1, p2 = dq.dq_translation_body(x1), dq.dq_translation_body(x2)
    pe = p2 - dq.quat_rotate(dq.quat_conj(qe), p1)
    np.testing.assert_allclose(dq.dq_translation_body(e), pe, atol=1e-8)
    assert same_pose(dq.dq_error(x1, x1), dq.dq_from_se3(pin.SE3.Identity()))


@given(se3s(), se3s(), st.floats(0, 1))
def test_sclerp_is_the_screw_path(A, B, s):
    x0, x1 = dq.dq_from_se3(A), dq.dq_from_se3(B)
    assert same_pose(dq.sclerp(x0, x1, 0.0), x0, 1e-9)
    assert same_pose(dq.sclerp(x0, x1, 1.0), x1, 1e-7)
    rel = A.inverse() * B
    if np.linalg.norm(pin.log3(rel.rotation)) < math.pi - 1e-3:
        ref = A * pin.exp6(pin.log6(rel) * s)
        assert same_pose(dq.sclerp(x0, x1, s), dq.dq_from_se3(ref), 1e-7)


def test_batched_operations_broadcast_and_match_single():
    rng = np.random.default_rng(3)
    Ts = [pin.SE3.Random() for _ in range(7)]
    X = np.stack([dq.dq_from_se3(T) for T in Ts])
    tw = rng.normal(size=(7, 6))
    for fn, args in [
        (dq.dq_mul, (X, X[::-1])),
        (dq.dq_ad, (X, tw)),
        (dq.dq_log, (X,)),
        (dq.dq_exp, (tw,)),
        (dq.dq_log_screw, (X,)),
        (dq.dq_exp_screw, (tw,)),
        (dq.dual_cross, (tw, tw[::-1])),
        (dq.twist_from_derivative, (X, X[::-1])),
        (dq.dq_normalize, (X * 1.1,)),
        (dq.dq_translation, (X,)),
    ]:
        batch = fn(*args)
        single = np.stack([fn(*(a[i] for a in args)) for i in range(7)])
        np.testing.assert_allclose(batch, single, atol=1e-12, err_msg=fn.__name__)
    # broadcasting: (7, 1, 8) against (1, 5, 6) -> (7, 5, 6)
    assert dq.dq_ad(X[:, None], tw[None, :5]).shape == (7, 5, 6)
    pts = rng.normal(size=(11, 3))
    out = dq.dq_transform_points(X[:, None], pts)
    assert out.shape == (7, 11, 3)
    np.testing.assert_allclose(out[2], (Ts[2].rotation @ pts.T).T + Ts[2].translation)


# --------------------------------------------------------------------------------------------
# Lemma 1 (eq. 19) along random smooth pose paths
# --------------------------------------------------------------------------------------------


@settings(max_examples=30, deadline=None)
@given(se3s(), twists, twists)
def test_lemma1_along_smooth_paths(T0, a, b):
    """½ d/dt R²(x) = 2 (log x · ω̂) with R² = 4 log x · log x.

    Finding: with the paper's inner product ⟨u, v⟩ = 4 u·v used on *both* sides, as printed,
    the right-hand side is 4× too large; the identity holds with the plain 6-vector dot product
    on the right (the factor 4 belongs to R² only).
    """

    def x_at(t: float) -> np.ndarray:
        return dq.dq_mul(dq.dq_from_se3(T0), dq.dq_exp_screw(0.3 * (t * a + t * t * b)))

    h = 1e-5
    for t in (0.1, 0.4, 0.7):
        x = x_at(t)
        if x[0] < -0.9:  # log is not smooth at −Ô (φ = 2π): stay away
            continue

        def r2(s: float) -> float:
            lg = dq.dq_log(x_at(s))
            return 4.0 * float(lg @ lg)

        lhs = 0.5 * (r2(t + h) - r2(t - h)) / (2 * h)
        xdot = (x_at(t + h) - x_at(t - h)) / (2 * h)
        rhs = 2.0 * float(dq.dq_log(x) @ dq.twist_from_derivative(x, xdot))
        assert lhs == pytest.approx(rhs, rel=1e-4, abs=1e-6)
        printed = 2.0 * 4.0 * float(dq.dq_log(x) @ dq.twist_from_derivative(x, xdot))
        if abs(rhs) > 1e-3:
            assert printed == pytest.approx(4.0 * lhs, rel=1e-4)


# --------------------------------------------------------------------------------------------
# Edge cases
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("phi", [0.0, 1e-15, 1e-10, 1e-7, 1e-6, 1e-5, 1e-3])
def test_log_near_identity_has_no_0_over_0(phi):
    n = np.array([0.0, 0.6, 0.8])
    q = np.r_[math.cos(phi / 2), math.sin(phi / 2) * n]
    x = dq.dq_from_rt(q, [0.1, -0.2, 0.3])
    lg = dq.dq_log(x)
    assert np.all(np.isfinite(lg))
    np.testing.assert_allclose(lg[:3], 0.5 * phi * n, atol=1e-15, rtol=1e-12)
    np.testing.assert_allclose(dq.dq_exp(lg), x, atol=1e-14)
    # batched path agrees with the single-pose path
    np.testing.assert_allclose(dq.dq_log(x[None])[0], lg, atol=1e-16, rtol=1e-13)


@pytest.mark.parametrize("phi", [math.pi - 1e-9, math.pi, math.pi + 1e-9, 2 * math.pi - 1e-7])
def test_log_near_pi_and_two_pi(phi):
    n = np.array([1.0, 0.0, 0.0])
    x = dq.dq_from_rt(np.r_[math.cos(phi / 2), math.sin(phi / 2) * n], [0.0, 0.0, 0.5])
    lg = dq.dq_log(x)
    np.testing.assert_allclose(lg[:3], 0.5 * phi * n, rtol=1e-9)
    np.testing.assert_allclose(dq.dq_exp(lg), x, atol=1e-9)


def test_log_of_minus_x_against_log_of_x():
    """x and −x are the same pose but their logs differ: φ and 2π − φ about opposite axes."""
    phi, n = 1.1, np.array([0.0, 0.0, 1.0])
    x = dq.dq_from_rt(np.r_[math.cos(phi / 2), math.sin(phi / 2) * n], [1.0, 2.0, 3.0])
    a, b = dq.dq_log(x), dq.dq_log(-x)
    np.testing.assert_allclose(a[:3], 0.5 * phi * n)
    np.testing.assert_allclose(b[:3], -0.5 * (2 * math.pi - phi) * n)
    np.testing.assert_allclose(b[3:], a[3:])  # the same body translation
    assert not np.allclose(a, b)
    # ±Ô both have log 0 (paper §2.5)
    ident = dq.dq_from_rt([1.0, 0, 0, 0], [0, 0, 0])
    np.testing.assert_array_equal(dq.dq_log(ident), np.zeros(6))
    np.testing.assert_array_equal(dq.dq_log(-ident), np.zeros(6))
    np.testing.assert_array_equal(dq.dq_log(-ident[None])[0], np.zeros(6))


def test_exp_of_zero_is_identity():
    np.testing.assert_array_equal(dq.dq_exp(np.zeros(6)), [1, 0, 0, 0, 0, 0, 0, 0])
    np.testing.assert_array_equal(dq.dq_exp_screw(np.zeros(6)), [1, 0, 0, 0, 0, 0, 0, 0])
    assert DualQuaternion.exp(np.zeros(6)).equivalent(DualQuaternion.identity(), 0.0)


def test_inputs_unit_only_to_1e_9_are_accepted():
    T = pin.SE3.Random()
    x = dq.dq_from_se3(T)
    off = x + 1e-9 * np.array([1, -1, 1, 1, -1, 1, 1, -1]) / math.sqrt(8)
    y = DualQuaternion(off)
    assert y.is_unit(1e-6)
    np.testing.assert_allclose(y.to_se3().homogeneous, T.homogeneous, atol=1e-8)
    np.testing.assert_allclose(y.log(), dq.dq_log(x), atol=1e-8)
    assert y.normalized().is_unit(1e-14)


def test_normalization_projects_the_papers_initial_pose():
    x0 = np.array([-0.6628, 0.0885, 0.2654, 0.6946, 0.2079, 1.9701, 0.2111, -0.5300])
    assert abs(x0[:4] @ x0[4:]) > 0.2  # the paper's pose is not a unit dual quaternion
    y = dq.dq_normalize(x0)
    n = dq.dq_norm(y)
    assert n[0] == pytest.approx(1.0, abs=1e-15)
    assert n[1] == pytest.approx(0.0, abs=1e-15)
    np.testing.assert_allclose(dq.dq_normalize(y), y, atol=1e-15)  # idempotent
    # the rotation is kept, and so is the part of the dual quaternion orthogonal to it
    np.testing.assert_allclose(y[:4], x0[:4] / np.linalg.norm(x0[:4]))
    with pytest.raises(InvalidPose, match="not a unit"):
        DualQuaternion(x0).log()


def test_inverse_of_non_unit_dual_quaternion():
    x = np.array([0.5, 0.2, -0.1, 0.3, 0.4, -0.7, 0.2, 0.1])
    e = dq.dq_mul(x, dq.dq_inverse(x))
    np.testing.assert_allclose(e, [1, 0, 0, 0, 0, 0, 0, 0], atol=1e-12)


@pytest.mark.parametrize(
    ("bad", "match"),
    [
        ([1, 0, 0, float("nan"), 0, 0, 0, 0], "NaN"),
        ([1, 0, 0, float("inf"), 0, 0, 0, 0], "NaN or inf"),
        ([1, 0, 0, 0, 0, 0, 0], r"shape \(\.\.\., 8\)"),
        ([0, 0, 0, 0, 0.1, 0.2, 0, 0], "real part is zero"),
        ("abc", "not numeric"),
        (3.0, "shape"),
    ],
)
def test_bad_input_raises_a_value_error_naming_it(bad, match):
    with pytest.raises(InvalidPose, match=match) as info:
        DualQuaternion(bad)
    assert isinstance(info.value, ValueError)


def test_from_rt_validates_and_normalises():
    with pytest.raises(InvalidPose, match="zero quaternion"):
        DualQuaternion.from_rt([0, 0, 0, 0], [0, 0, 0])
    with pytest.raises(InvalidPose, match="translation"):
        DualQuaternion.from_rt([1, 0, 0, 0], [0, 0])
    x = DualQuaternion.from_rt([2.0, 0, 0, 0], [1, 2, 3])
    assert x.is_unit(1e-15)
    np.testing.assert_allclose(x.translation(), [1, 2, 3])


def test_coefficients_cannot_be_corrupted_through_views():
    src = np.array([1.0, 0, 0, 0, 0, 0, 0, 0])
    x = DualQuaternion(src)
    src[0] = 5.0  # the caller's array is copied at construction
    assert x.coeffs[0] == 1.0
    with pytest.raises(ValueError):
        x.coeffs[0] = 2.0
    r = x.rotation()
    r[0] = 7.0  # views are copies
    assert x.coeffs[0] == 1.0


def test_batch_class_api():
    Ts = [pin.SE3.Random() for _ in range(4)]
    X = DualQuaternion(np.stack([dq.dq_from_se3(T) for T in Ts]))
    assert X.shape == (4,) and len(X) == 4
    Y = X * X.conj()
    assert Y.equivalent(DualQuaternion.identity((4,)), 1e-12)
    np.testing.assert_allclose(X[1].to_se3().homogeneous, Ts[1].homogeneous, atol=1e-12)
    assert X.log().shape == (4, 6)
    assert [x.shape for x in X] == [()] * 4


@pytest.mark.parametrize("s", [2.2250738585072014e-308, 5e-324, 1e-200, 1e-12, 9.9e-7])
def test_log_near_minus_identity_is_finite(s):
    """Near −O (w < 0, tiny |q_v| = s) the factor ``atan2(s, w)/s ≈ π/s`` overflowed to inf
    for s ~ 1e-308; the log must be ``π n`` (φ/2 ≈ π about the axis n), finite, in both the
    one-quaternion and the batched paths, within 1e-12."""
    q = np.array([-math.sqrt(1.0 - s * s), 0.0, 0.0, s])
    expected = np.array([0.0, 0.0, math.atan2(s, q[0])])
    np.testing.assert_allclose(dq.quat_log(q), expected, atol=1e-12)
    np.testing.assert_allclose(dq.quat_log(np.stack([q, q])), [expected, expected], atol=1e-12)
