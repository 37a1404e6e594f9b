"""Task-space laws (issue 4, DESIGN.md §4): algebra against dualquat, linearisation, convergence
on a free rigid body, and the λ switch / sign pitfall of the paper's eq. 29/35."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dq_taskspace import InvalidInput, laws
from dq_taskspace.geometry import dualquat as dq
from dq_taskspace.laws import LAWS, DQLaw, make_law
from dq_taskspace.laws import Setpoint as Reference
from dq_taskspace.trajectories.trajectory import Circle, Line

KP6 = np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
KD6 = np.array([0.5, 0.6, 0.7, 0.8, 0.9, 1.1])

# --------------------------------------------------------------------------------------------
# strategies and helpers
# --------------------------------------------------------------------------------------------

quats = (
    st.tuples(*[st.floats(-1, 1)] * 4)
    .map(np.array)
    .filter(lambda q: np.linalg.norm(q) > 0.1)
    .map(lambda q: q / np.linalg.norm(q))
)
vec3 = st.tuples(*[st.floats(-1, 1)] * 3).map(np.array)
poses = st.builds(dq.dq_from_rt, quats, vec3)
twists = st.tuples(*[st.floats(-2, 2)] * 6).map(np.array)
refs = st.builds(Reference, poses, twists, twists)


def random_pose(rng: np.random.Generator, t_scale: float = 0.5) -> np.ndarray:
    q = rng.normal(size=4)
    return dq.dq_from_rt(q / np.linalg.norm(q), t_scale * rng.normal(size=3))


def reference_accel(
    name: str, x: np.ndarray, tw: np.ndarray, r: Reference, kp, kd, lam: int = 1
) -> np.ndarray:
    """Each law written with the batched dualquat functions, independently of the kernels."""
    kp, kd = np.broadcast_to(kp, 6), np.broadcast_to(kd, 6)
    e = dq.dq_error(r.x_d, x)
    ec = dq.dq_conj(e)
    W = dq.dq_ad(ec, r.twist_d)
    we = tw - W
    U = dq.dq_ad(ec, r.dtwist_d) + dq.dual_cross(W, we)
    theta = dq.dq_log_screw(e)[:3]  # log3(R_dᵀR), angle ≤ π
    if name == "dq":
        return U - kp * 2.0 * dq.dq_log(lam * e) - kd * we
    if name == "se3":
        return U - kp * dq.dq_log_screw(e) - kd * we
    if name == "geodesic":
        R, Rd = dq.quat_to_matrix(x[:4]), dq.quat_to_matrix(r.x_d[:4])
        t, td = dq.dq_translation(x), dq.dq_translation(r.x_d)
        wd, vd = r.twist_d[:3], r.twist_d[3:]
        tdd_d = Rd @ (r.dtwist_d[3:] + np.cross(wd, vd))
        tdd = tdd_d - kp[3:] * (t - td) - kd[3:] * (R @ tw[3:] - Rd @ vd)
        ang = U[:3] - kp[:3] * theta - kd[:3] * we[:3]
        return np.r_[ang, R.T @ tdd - np.cross(tw[:3], tw[3:])]
    if name == "decoupled":
        pe = dq.dq_translation_body(e)
        pdot = we[3:] - np.cross(we[:3], pe)
        a = -kp[:3] * theta - kd[:3] * we[:3]
        b = -kp[3:] * pe - kd[3:] * pdot
        return U + np.r_[a, b + np.cross(a, pe) + np.cross(we[:3], pdot)]
    raise AssertionError(name)


def simulate(law, reference, x0, tw0, duration: float, dt: float = 2e-3):
    """Free rigid body with the body-twist derivative applied exactly (DESIGN.md §4):
    ω̂ += dt a, then x ← x ∘ exp_screw(dt ω̂) (semi-implicit Euler on the group).

    Returns (x_final, pos_err (N,), rot_err (N,), e_w (N,) scalar part of ê = x_d* x).
    """
    n = round(duration / dt)
    x, tw = np.array(x0, dtype=float), np.array(tw0, dtype=float)
    pos, rot, ew = np.empty(n + 1), np.empty(n + 1), np.empty(n + 1)
    for k in range(n + 1):
        r = reference(k * dt)
        out = law.compute(x, tw, r)
        pos[k], rot[k] = out.position_error_m, out.orientation_error_rad
        ew[k] = dq.dq_error(r.x_d, x)[0]
        if k == n:
            break
        assert np.all(np.isfinite(out.accel))
        tw = tw + dt * out.accel
        x = dq.dq_mul(x, dq.dq_exp_screw(dt * tw))
        if k % 100 == 0:
            x = dq.dq_normalize(x)
    return x, pos, rot, ew


def constant(x_d: np.ndarray):
    ref = Reference(x_d, np.zeros(6), np.zeros(6))
    return lambda t: ref


# --------------------------------------------------------------------------------------------
# construction and validation
# --------------------------------------------------------------------------------------------


def _isort_key(name: str) -> tuple[int, str]:
    """ruff's RUF022 order: CONSTANTS, then Classes, then functions."""
    return (0 if name.isupper() else 1 if name[0].isupper() else 2, name)


def test_registry_and_all() -> None:
    assert LAWS == ("dq", "se3", "geodesic", "decoupled")
    assert laws.__all__ == sorted(laws.__all__, key=_isort_key)
    for name in LAWS:
        law = make_law(name, 2.0, 1.0)
        assert law.name == name
        assert law.lambda_switches == 0


def test_unknown_law_named() -> None:
    with pytest.raises(InvalidInput, match="'pd'"):
        make_law("pd", 1.0, 1.0)


def test_unknown_option_named() -> None:
    with pytest.raises(InvalidInput, match="delta"):
        make_law("se3", 1.0, 1.0, delta=0.1)


@pytest.mark.parametrize("name", LAWS)
def test_gains_scalar_and_six(name: str) -> None:
    law = make_law(name, 3.0, [1, 2, 3, 4, 5, 6])
    np.testing.assert_array_equal(law.kp, np.full(6, 3.0))
    np.testing.assert_array_equal(law.kd, [1, 2, 3, 4, 5, 6])
    law.kp[0] = -1.0  # a copy: the law is not corrupted
    assert law.kp[0] == 3.0


BAD_GAINS = [0.0, -1.0, math.nan, math.inf, [1, 2], [1.0] * 7, [1, 1, 1, 1, 1, 0], "abc", True]


@pytest.mark.parametrize("name", LAWS)
@pytest.mark.parametrize("bad", BAD_GAINS, ids=repr)
@pytest.mark.parametrize("which", ["kp", "kd"])
def test_bad_gains_named(name: str, bad, which: str) -> None:
    gains = {"kp": 1.0, "kd": 1.0, which: bad}
    with pytest.raises(InvalidInput, match=which) as exc:
        make_law(name, gains["kp"], gains["kd"])
    assert exc.value.name == which


@pytest.mark.parametrize("delta", [-0.1, 1.5, math.nan, "x"])
def test_bad_delta_named(delta) -> None:
    with pytest.raises(InvalidInput, match="delta"):
        DQLaw(1.0, 1.0, delta=delta)


def test_bad_sign_named() -> None:
    with pytest.raises(InvalidInput, match="sign"):
        DQLaw(1.0, 1.0, sign="other")


# --------------------------------------------------------------------------------------------
# algebra: the plain-float kernels against dualquat
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", LAWS)
@pytest.mark.parametrize("gains", ["equal", "vector"])
@settings(max_examples=60, deadline=None)
@given(x=poses, tw=twists, r=refs)
def test_law_matches_dualquat(name: str, gains: str, x, tw, r) -> None:
    kp, kd = (4.0, 2.0) if gains == "equal" else (KP6, KD6)
    law = make_law(name, kp, kd)
    args = [a.copy() for a in (x, tw, *r)]
    out = law.compute(x, tw, r)
    lam = 1 if dq.dq_error(r.x_d, x)[0] >= 0.0 else -1
    want = reference_accel(name, x, tw, r, kp, kd, lam)
    np.testing.assert_allclose(out.accel, want, rtol=0, atol=1e-9)
    assert out.accel.shape == (6,)
    # error report: base-frame distance and double-cover-aware angle
    e = dq.dq_error(r.x_d, x)
    dist = np.linalg.norm(dq.dq_translation(x) - dq.dq_translation(r.x_d))
    assert out.position_error_m == pytest.approx(dist, abs=1e-12)
    assert out.orientation_error_rad == pytest.approx(float(dq.rotation_angle(e[:4])), abs=1e-9)
    # inputs untouched
    for a, b in zip(args, (x, tw, *r), strict=True):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("name", LAWS)
@settings(max_examples=30, deadline=None)
@given(r=refs)
def test_zero_error_gives_feedforward(name: str, r: Reference) -> None:
    """On the reference (x = x_d, ω̂ = ω̂_d) every law returns Ω̂_d: the feed-forward is exact."""
    out = make_law(name, KP6, KD6).compute(r.x_d, r.twist_d, r)
    np.testing.assert_allclose(out.accel, r.dtwist_d, atol=1e-12)
    assert out.position_error_m < 1e-12
    assert out.orientation_error_rad < 1e-7


@pytest.mark.parametrize("name", LAWS)
@pytest.mark.parametrize(
    "q",
    [[1, 0, 0, 0], [-1, 0, 0, 0], [0, 1, 0, 0], [0, 0.6, 0, 0.8], [1e-12, 1, 0, 0],
     [math.cos(1e-9), math.sin(1e-9), 0, 0], [-math.cos(1e-9), math.sin(1e-9), 0, 0]],
    ids=["O", "-O", "pi-x", "pi-xz", "near-pi", "tiny", "near--O"],
)  # fmt: skip
def test_special_errors_finite(name: str, q) -> None:
    """Identity, −Ô, half turns and their neighbourhoods give finite, bounded outputs."""
    ident = np.array([1.0, 0, 0, 0, 0, 0, 0, 0])
    x = dq.dq_from_rt(np.array(q, dtype=float), [0.1, -0.2, 0.3])
    out = make_law(name, KP6, KD6).compute(
        x, np.zeros(6), Reference(ident, np.zeros(6), np.zeros(6))
    )
    assert np.all(np.isfinite(out.accel))
    # rotation feedback ≤ k_p · π on the short sheet (≤ k_p · 2·acos(−δ) for dq)
    assert np.abs(out.accel[:3]).max() <= KP6[:3].max() * math.pi + 1e-9
    assert 0.0 <= out.orientation_error_rad <= math.pi


def test_pose_sign_irrelevant_except_dq_lambda() -> None:
    """x and −x are the same pose: se3, geodesic, decoupled give the same output."""
    rng = np.random.default_rng(3)
    for _ in range(20):
        x, xd = random_pose(rng), random_pose(rng)
        r = Reference(xd, rng.normal(size=6), rng.normal(size=6))
        tw = rng.normal(size=6)
        for name in ("se3", "geodesic", "decoupled"):
            a = make_law(name, KP6, KD6).compute(x, tw, r).accel
            b = make_law(name, KP6, KD6).compute(-x, tw, r).accel
            np.testing.assert_allclose(a, b, atol=1e-12)
        # dq: a fresh law picks λ from the sign, so −x is also handled the short way
        a = make_law("dq", KP6, KD6).compute(x, tw, r).accel
        b = make_law("dq", KP6, KD6).compute(-x, tw, r).accel
        np.testing.assert_allclose(a, b, atol=1e-12)


@settings(max_examples=50, deadline=None)
@given(x=poses, tw=twists)
def test_eq34_translation_dynamics_has_factor_two(x, tw) -> None:
    """Regulation to Ô with the dq law: the body-frame p obeys
    p̈ = −k_p p − k_d ṗ + 2 k_p r × p − ω × ṗ (r = log q); the paper's eq. 34 prints k_p r × p."""
    if x[0] < 0.0:
        x = -x  # λ = +1
    kp, kd = 2.5, 1.5
    ident = np.array([1.0, 0, 0, 0, 0, 0, 0, 0])
    a = DQLaw(kp, kd).compute(x, tw, Reference(ident, np.zeros(6), np.zeros(6))).accel
    p, r = dq.dq_translation_body(x), dq.quat_log(x[:4])
    w, v = tw[:3], tw[3:]
    pdot = v - np.cross(w, p)  # eq. 11
    pddot = a[3:] - np.cross(w, pdot) - np.cross(a[:3], p)  # eq. 23
    base = -kp * p - kd * pdot - np.cross(w, pdot)
    np.testing.assert_allclose(pddot, base + 2 * kp * np.cross(r, p), atol=1e-9)
    if np.linalg.norm(np.cross(r, p)) > 1e-3:
        assert np.abs(pddot - (base + kp * np.cross(r, p))).max() > 1e-4


# --------------------------------------------------------------------------------------------
# linearisation: equal gains -> the same closed loop near the reference
# --------------------------------------------------------------------------------------------


def _perturbed(rng, r: Reference, eps: float):
    xi, eta = rng.normal(size=6), rng.normal(size=6)
    x = dq.dq_mul(r.x_d, dq.dq_exp_screw(eps * xi))
    return x, r.twist_d + eps * eta


@pytest.mark.parametrize("seed", range(8))
def test_linearisation_equal_without_reference_rotation(seed: int) -> None:
    """With equal gains and ω_d = 0 the four laws agree to first order in the error:
    their difference shrinks like ε² while the feedback itself is O(ε). (ω̇_d = 0 too: the
    reference frame does not rotate at all.)"""
    rng = np.random.default_rng(seed)
    tw_d = np.r_[0.0, 0.0, 0.0, rng.normal(size=3)]
    dtw_d = np.r_[0.0, 0.0, 0.0, rng.normal(size=3)]
    r = Reference(random_pose(rng), tw_d, dtw_d)
    for eps in (1e-3, 1e-4):
        x, tw = _perturbed(np.random.default_rng(seed + 100), r, eps)
        outs = {n: make_law(n, 3.0, 2.0).compute(x, tw, r).accel for n in LAWS}
        fb = np.abs(outs["dq"] - r.dtwist_d).max()
        assert fb > 1e-2 * eps  # the feedback is first order ...
        for n in LAWS[1:]:
            # ... the differences are second order (constant × ε², constant ≲ 50 here)
            assert np.abs(outs[n] - outs["dq"]).max() < 50.0 * eps**2, n


@pytest.mark.parametrize("seed", range(8))
def test_linearisation_with_reference_rotation(seed: int) -> None:
    """With ω_d ≠ 0, dq, se3 and decoupled still agree to first order; geodesic differs at first
    order by the rotating-frame terms of a base-frame PD seen in the body frame:
    −W×(W×p_e) − 2 W×v_e − A×p_e − k_d W×p_e (W = R_eᵀω_d, A = R_eᵀΩ_d,ω)."""
    rng = np.random.default_rng(seed)
    r = Reference(random_pose(rng), rng.normal(size=6), rng.normal(size=6))
    kp, kd = 3.0, 2.0
    for eps in (1e-3, 1e-4):
        x, tw = _perturbed(np.random.default_rng(seed + 100), r, eps)
        outs = {n: make_law(n, kp, kd).compute(x, tw, r).accel for n in LAWS}
        for n in ("se3", "decoupled"):
            assert np.abs(outs[n] - outs["dq"]).max() < 50.0 * eps**2, n
        e = dq.dq_error(r.x_d, x)
        pe = dq.dq_translation_body(e)
        W = dq.dq_ad(dq.dq_conj(e), r.twist_d)
        A = dq.dq_ad(dq.dq_conj(e), r.dtwist_d)
        ve = (tw - W)[3:]
        w, a = W[:3], A[:3]
        predicted = -np.cross(w, np.cross(w, pe)) - 2 * np.cross(w, ve) - np.cross(a, pe)
        predicted -= kd * np.cross(w, pe)
        diff = outs["geodesic"] - outs["dq"]
        assert np.abs(diff[:3]).max() < 50.0 * eps**2
        assert np.abs(predicted).max() > 1e-2 * eps  # the difference is really first order
        assert np.abs(diff[3:] - predicted).max() < 50.0 * eps**2


# --------------------------------------------------------------------------------------------
# closed loop on a free rigid body
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", LAWS)
@pytest.mark.parametrize("seed", range(4))
def test_regulation_converges_from_random_poses(name: str, seed: int) -> None:
    rng = np.random.default_rng(seed)
    x_d, x0 = random_pose(rng), random_pose(rng)
    tw0 = 0.5 * rng.normal(size=6)
    law = make_law(name, 4.0, 4.0)
    _, pos, rot, _ = simulate(law, constant(x_d), x0, tw0, duration=10.0)
    assert pos[-1] < 1e-4 and rot[-1] < 1e-4, (pos[0], rot[0], pos[-1], rot[-1])
    assert law.lambda_switches <= 1


@pytest.mark.parametrize("name", LAWS)
@pytest.mark.parametrize("kind", ["line", "circle"])
def test_tracking_converges(name: str, kind: str) -> None:
    """Start 0.2 m and 0.5 rad off the reference's start, at rest, the reference already moving
    (ramp 0): the error converges for every law, to the O(dt) left by holding the acceleration
    over each 2 ms step (see test_tracking_residual_is_discretisation)."""
    rng = np.random.default_rng(7)
    start = random_pose(rng)
    if kind == "line":
        traj = Line(start, [0.2, 0.2, 0.2])
    else:
        traj = Circle(start, radius=0.3, period=4.0, tilt=0.4, plane="yz")
    offset = dq.dq_exp_screw(np.r_[0.5 * np.array([0.6, 0.0, 0.8]), 0.1, -0.15, 0.05])
    x0 = dq.dq_mul(start, offset)
    law = make_law(name, [6, 6, 6, 9, 9, 9], [5, 5, 5, 6, 6, 6])
    _, pos, rot, _ = simulate(law, traj, x0, np.zeros(6), duration=8.0)
    assert pos[0] > 0.1 and rot[0] > 0.4
    assert pos[-1] < 1e-3 and rot[-1] < 1e-3, (pos[-1], rot[-1])


def test_tracking_residual_is_discretisation() -> None:
    """The residual tracking error on the circle halves with the step: it is the integrator's
    zero-order hold, not the law."""
    rng = np.random.default_rng(7)
    start = random_pose(rng)
    traj = Circle(start, radius=0.3, period=4.0, tilt=0.4, plane="yz")
    res = []
    for dt in (2e-3, 1e-3):
        law = make_law("dq", [6, 6, 6, 9, 9, 9], [5, 5, 5, 6, 6, 6])
        _, pos, rot, _ = simulate(law, traj, start, traj(0.0).twist_d, 6.0, dt=dt)
        res.append((pos[-1], rot[-1]))
    assert 1.8 < res[0][0] / res[1][0] < 2.2
    assert 1.8 < res[0][1] / res[1][1] < 2.2


def test_paths_geodesic_straight_in_base_decoupled_straight_in_body() -> None:
    """From rest, the geodesic law moves the origin on the base-frame segment to the target;
    the decoupled law keeps the body-frame p on its initial ray (it omits ω × p), so the base
    path curves; the dq law does neither."""
    x0 = dq.dq_from_rt(dq.quat_exp(np.array([0.0, 0.0, math.pi / 4])), [1.0, 0.0, 0.0])
    x_d = dq.dq_from_rt(np.array([1.0, 0.0, 0.0, 0.0]), np.zeros(3))
    kp, kd = [1, 1, 1, 8, 8, 8], [0.5, 0.5, 0.5, 4, 4, 4]  # the paper's Fig. 3 gains

    def path(name):
        law = make_law(name, kp, kd)
        x, tw, ts, ps = x0.copy(), np.zeros(6), [], []
        for _ in range(3000):
            out = law.compute(x, tw, Reference(x_d, np.zeros(6), np.zeros(6)))
            tw = tw + 2e-3 * out.accel
            x = dq.dq_mul(x, dq.dq_exp_screw(2e-3 * tw))
            ts.append(dq.dq_translation(x))
            ps.append(dq.dq_translation_body(x))
        return np.array(ts), np.array(ps)

    def off_line(pts, direction):
        d = direction / np.linalg.norm(direction)
        return np.abs(np.cross(pts, d)).max()

    t_geo, _ = path("geodesic")
    _, p_dec = path("decoupled")
    t_dec, _ = path("decoupled")
    t_dq, p_dq = path("dq")
    t0, p0 = dq.dq_translation(x0), dq.dq_translation_body(x0)
    # straight to O(dt) (a constant-twist step is a screw, not a straight segment): 3.6e-4 m
    assert off_line(t_geo, t0) < 1e-3
    assert off_line(p_dec, p0) < 1e-3
    assert off_line(t_dec, t0) > 3e-2  # the spiral of Fig. 3(b): 0.096 m
    assert off_line(t_dq, t0) > 3e-2 and off_line(p_dq, p0) > 3e-2  # 0.079 m, 0.135 m


# --------------------------------------------------------------------------------------------
# the λ switch and the sign of eq. 29/35
# --------------------------------------------------------------------------------------------


def _negative_scalar_start():
    """Target identity; start rotated by 240° about z (scalar part cos 120° = −0.5 < 0: the
    short way is 120° the other way, to ê = −Ô) and translated."""
    x_d = dq.dq_from_rt(np.array([1.0, 0.0, 0.0, 0.0]), np.zeros(3))
    ang = 4.0 * math.pi / 3.0
    q = np.array([math.cos(ang / 2), 0.0, 0.0, math.sin(ang / 2)])
    x0 = dq.dq_from_rt(q, [0.3, -0.2, 0.1])
    assert dq.dq_error(x_d, x0)[0] < -0.4
    return x_d, x0


def test_negative_scalar_goes_the_short_way() -> None:
    x_d, x0 = _negative_scalar_start()
    law = DQLaw(2.0, 3.0)
    x, pos, rot, ew = simulate(law, constant(x_d), x0, np.zeros(6), duration=10.0)
    assert law.lam == -1 and law.lambda_switches == 0
    assert dq.dq_error(x_d, x)[0] == pytest.approx(-1.0, abs=1e-6)  # reached −Ô
    assert rot.max() <= rot[0] + 1e-9  # never further than 120°: the short way
    assert np.all(np.diff(rot) <= 1e-9)  # and monotonically (overdamped gains)
    assert ew.max() < 0.0  # the scalar part never crossed 0
    assert pos[-1] < 1e-3


def test_paper_sign_goes_the_long_way() -> None:
    """Eq. 29/35 as printed (−2k_p λ log(λê)): with λ = −1 the rotation turns the long way
    (through the half turn) and the translation feedback is reversed until λ flips."""
    x_d, x0 = _negative_scalar_start()
    law = DQLaw(2.0, 3.0, sign="paper")
    x, pos, rot, ew = simulate(law, constant(x_d), x0, np.zeros(6), duration=10.0)
    assert rot.max() > math.pi - 1e-3  # passed the half turn: 240° the long way
    assert ew[0] < 0.0 < ew[-1]  # the scalar part crossed 0
    assert law.lambda_switches == 1  # the hysteresis rescues it once
    assert dq.dq_error(x_d, x)[0] == pytest.approx(1.0, abs=1e-6)  # ended at +Ô
    assert pos.max() > 1.5 * pos[0]  # the translation was pushed away meanwhile
    # with λ fixed from the start (δ = 1: the paper's eq. 28 alone) it never settles
    law = DQLaw(2.0, 3.0, sign="paper", delta=1.0)
    _, pos, rot, _ = simulate(law, constant(x_d), x0, np.zeros(6), duration=4.0)
    assert law.lambda_switches == 0
    half = len(pos) // 2
    assert pos[-1] > 5.0 * pos[0]  # translation diverges (+k_p p_e) ...
    assert np.all(np.diff(pos[half:]) > 0.0)  # ... and is still growing


IDENT = np.array([1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
ZERO_REF = Reference(IDENT, np.zeros(6), np.zeros(6))


def _pose_with_scalar(w: float) -> np.ndarray:
    """A pose whose error to the identity has quaternion scalar part w (axis x)."""
    return dq.dq_from_rt(np.array([w, math.sqrt(1 - w * w), 0.0, 0.0]), [0.1, 0.0, 0.0])


def _law_with_lambda(lam: int, delta: float = 0.2) -> DQLaw:
    law = DQLaw(1.0, 1.0, delta=delta)
    w = 0.5 * lam
    law.compute(_pose_with_scalar(w), np.zeros(6), Reference(IDENT, np.zeros(6), np.zeros(6)))
    assert law.lam == lam
    return law


def test_lambda_initial_choice_and_reset() -> None:
    law = DQLaw(1.0, 1.0)
    assert law.lam == 0
    law.compute(_pose_with_scalar(-0.3), np.zeros(6), ZERO_REF)
    assert law.lam == -1 and law.lambda_switches == 0
    law.compute(_pose_with_scalar(0.9), np.zeros(6), ZERO_REF)  # λ ê_w = −0.9 < −δ
    assert law.lam == 1 and law.lambda_switches == 1
    law.reset()
    assert law.lam == 0 and law.lambda_switches == 0
    law.compute(_pose_with_scalar(0.0), np.zeros(6), ZERO_REF)
    assert law.lam == 1  # eq. 28: q_s ≥ 0 -> +1


@pytest.mark.parametrize("delta", [0.1, 0.2, 0.3])
def test_no_chattering_near_zero_scalar(delta: float) -> None:
    """ê_w hovering in (−δ, δ) — noise and oscillation around 0 — never flips λ; the plain sign
    rule (δ = 0) flips at nearly every crossing."""
    rng = np.random.default_rng(0)
    ws = 0.9 * delta * np.sin(np.linspace(0, 40 * math.pi, 2000)) + rng.uniform(
        -0.05 * delta, 0.05 * delta, 2000
    )
    law = DQLaw(1.0, 1.0, delta=delta)
    plain = DQLaw(1.0, 1.0, delta=0.0)
    for w in ws:
        x = _pose_with_scalar(float(w))
        law.compute(x, np.zeros(6), ZERO_REF)
        plain.compute(x, np.zeros(6), ZERO_REF)
    assert law.lambda_switches == 0
    assert plain.lambda_switches >= 20


@pytest.mark.parametrize("lam", [1, -1])
def test_switch_exactly_past_delta(lam: int) -> None:
    law = _law_with_lambda(lam)
    law.compute(_pose_with_scalar(-lam * 0.19), np.zeros(6), ZERO_REF)
    assert law.lambda_switches == 0
    law.compute(_pose_with_scalar(-lam * 0.21), np.zeros(6), ZERO_REF)
    assert law.lambda_switches == 1 and law.lam == -lam


def test_hysteresis_keeps_log_continuous() -> None:
    """On the active sheet the feedback is continuous through ê_w = 0 (φ through π)."""
    law = _law_with_lambda(1)
    outs = [
        law.compute(_pose_with_scalar(w), np.zeros(6), ZERO_REF).accel
        for w in np.linspace(0.05, -0.15, 201)
    ]
    assert law.lambda_switches == 0
    steps = np.abs(np.diff(np.array(outs), axis=0)).max()
    assert steps < 0.01


def test_tracking_lambda_switches_at_most_once() -> None:
    """A tracking run starting with a negative-scalar error on a turning circle: one choice of
    λ at the start, then no switching while converging."""
    start = dq.dq_from_rt(np.array([1.0, 0.0, 0.0, 0.0]), np.zeros(3))
    traj = Circle(start, radius=0.2, period=3.0, tilt=0.5)
    ang = 1.3 * math.pi
    x0 = dq.dq_from_rt(np.array([math.cos(ang / 2), 0.0, math.sin(ang / 2), 0.0]), [0, 0.1, 0])
    law = DQLaw(4.0, 4.0)
    _, pos, rot, ew = simulate(law, traj, x0, np.zeros(6), duration=8.0)
    assert ew[0] < 0
    assert law.lambda_switches <= 1
    assert pos[-1] < 3e-3 and rot[-1] < 3e-3  # O(dt) residual, as in test_tracking_converges
    assert rot.max() <= rot[0] + 0.2  # no detour through the long way
