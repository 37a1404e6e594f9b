"""The free rigid body of the paper (eq. 22): geometric integrator, kinematic law (26), SE(2).

Tolerances: unit-ness 1e-12 (round-off only, no renormalisation); closed forms 1e-9 to 1e-6
as stated per test (the integrator is order 2 at dt = 1e-3).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from dq_taskspace.errors import InvalidInput, InvalidPose
from dq_taskspace.geometry import dualquat as dq
from dq_taskspace.laws import make_law
from dq_taskspace.sim import rigid_body as rb


def random_pose(rng: np.random.Generator, scale: float = 1.0) -> np.ndarray:
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    return np.asarray(dq.dq_from_rt(q, scale * rng.normal(size=3)), dtype=float)


def unit_defects(x: np.ndarray) -> tuple[float, float]:
    """max |‖q‖ − 1| and max |q · q°| over a trace (N, 8)."""
    q, qo = x[:, :4], x[:, 4:]
    return float(np.abs(np.linalg.norm(q, axis=1) - 1).max()), float(np.abs((q * qo).sum(1)).max())


@pytest.mark.parametrize("scheme", rb.SCHEMES)
def test_constant_twist_is_exact(scheme: str) -> None:
    """With zero input the flow is x0 ∘ exp(½ T ω̂0) exactly (1e-12), for every scheme."""
    rng = np.random.default_rng(1)
    x0 = random_pose(rng)
    twist = np.array([0.7, -1.1, 0.4, 0.3, 0.9, -0.5])
    res = rb.simulate(
        None, x0, twist, duration=2.0, dt=0.01, accel=lambda t, x, w: np.zeros(6), scheme=scheme
    )
    expected = dq.dq_mul(x0, dq.dq_exp_screw(2.0 * twist))
    np.testing.assert_allclose(res.x[-1], expected, atol=1e-12)
    np.testing.assert_allclose(res.twist[-1], twist, atol=0)


@pytest.mark.slow
def test_unit_norm_over_1e5_steps_without_renormalising() -> None:
    """10⁵ cg2 steps of a tumbling, accelerating body: ‖q‖ = 1 and q·q° = 0 to 1e-12."""

    def accel(t: float, x: np.ndarray, w: np.ndarray) -> np.ndarray:
        s, c = math.sin(t), math.cos(0.7 * t)
        return np.array([s, c, 0.5 * s * c, c, -s, 0.3]) - 0.05 * w

    x0 = random_pose(np.random.default_rng(2), scale=2.0)
    res = rb.simulate(
        None, x0, np.array([3.0, -2.0, 1.0, 0.5, 0.0, -1.0]), duration=100.0, dt=1e-3,
        accel=accel, record_every=50,
    )  # fmt: skip
    assert len(res.t) == 2001 and res.t[-1] == pytest.approx(100.0)
    norm_err, ortho_err = unit_defects(res.x)
    assert norm_err < 1e-12, norm_err
    assert ortho_err < 1e-12, ortho_err
    # the body did move a lot (not a test that cannot fail): several full turns
    assert rb.rotation_turned(res.x) > 50.0


def _dq_run(dt: float, scheme: str) -> np.ndarray:
    rng = np.random.default_rng(3)
    x0 = random_pose(rng)
    x0 = x0 if x0[0] >= 0 else -x0
    law = make_law("dq", [2.0, 1.5, 1.0, 3.0, 2.5, 2.0], 1.2)
    res = rb.simulate(
        law, x0, np.array([0.5, -0.4, 0.8, 0.2, -0.3, 0.1]), duration=2.0, dt=dt, scheme=scheme,
        record_every=round(0.5 / dt),
    )  # fmt: skip
    assert res.lambda_switches == 0
    return res.x


def test_matches_fine_step_reference_with_expected_order() -> None:
    """cg2 / cg3 converge to a fine-step cg3 solution at orders 2 / 3 on the dq closed loop."""
    ref = _dq_run(1e-3, "cg3")
    err = {}
    for scheme in ("cg2", "cg3"):
        for dt in (0.02, 0.01):
            err[scheme, dt] = float(np.abs(_dq_run(dt, scheme) - ref).max())
    assert err["cg2", 0.01] < 1e-3
    assert 3.0 < err["cg2", 0.02] / err["cg2", 0.01] < 5.0  # order 2: ratio ≈ 4
    assert 6.0 < err["cg3", 0.02] / err["cg3", 0.01] < 10.0  # order 3: ratio ≈ 8
    # the default step used elsewhere (cg2, 1e-3) against the fine reference (cg3, 2.5e-4)
    fine = _dq_run(2.5e-4, "cg3")
    assert float(np.abs(_dq_run(1e-3, "cg2") - fine).max()) < 2e-6


def test_planar_motion_stays_in_se2() -> None:
    x0 = rb.se2_pose(1.0, 0.0, math.pi / 2)
    law = make_law("dq", [1, 1, 1, 8, 8, 8], [0.5, 0.5, 0.5, 4, 4, 4])
    res = rb.simulate(law, x0, duration=3.0, dt=2e-3, planar=True)
    assert np.abs(res.x[:, [1, 2, 4, 7]]).max() < 1e-15
    xyth = rb.se2_coords(res.x)
    np.testing.assert_allclose(xyth[0], [1.0, 0.0, math.pi / 2], atol=1e-15)
    with pytest.raises(InvalidPose, match="SE\\(2\\)"):
        rb.simulate(law, random_pose(np.random.default_rng(0)), duration=1.0, planar=True)


@pytest.mark.parametrize("seed", range(6))
def test_random_starts_converge_under_dq(seed: int) -> None:
    """Regulation (35, corrected sign) from random poses and twists reaches ±Ô (log < 1e-6)."""
    rng = np.random.default_rng(100 + seed)
    x0 = random_pose(rng, scale=1.5)
    twist0 = rng.normal(size=6) if seed % 2 else np.zeros(6)
    res = rb.simulate(make_law("dq", 4.0, 4.0), x0, twist0, duration=14.0, dt=5e-3)
    assert res.log_error_norm[-1] < 1e-6
    if seed % 2 == 0:  # at rest: λ of eq. (28) picks the near equilibrium, no switch
        assert np.sign(res.x[-1, 0]) == np.sign(x0[0])
        assert res.lambda_switches == 0


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("kp", [0.5, 2.0])
def test_kinematic_law_26_w_decays_exponentially(seed: int, kp: float) -> None:
    """Under ω̂ = −2k_p log x: φ and ‖p‖ decay as e^{−k_p t}, so W = ½R² decays as e^{−2k_p t}
    (rel. 2e-5: Heun's global error 2·(k_p dt)³/6 per step, 8e-6 at k_p = 2, t = 3 s). The
    paper's printed Ẇ = −k_p W (W0 e^{−k_p t}) is off by a factor 2 in the rate.
    """
    rng = np.random.default_rng(seed)
    x0 = random_pose(rng)  # either sign of q_s: λ = 1 (eq. 26) takes the long way, still exact
    res = rb.simulate_kinematic(x0, kp, duration=3.0, dt=1e-3)
    w0 = res.w[0]
    np.testing.assert_allclose(res.w, w0 * np.exp(-2 * kp * res.t), rtol=2e-5)
    r = np.sqrt(2 * res.w)
    np.testing.assert_allclose(r, r[0] * np.exp(-kp * res.t), rtol=1e-5)
    paper = w0 * np.exp(-kp * res.t)
    assert res.w[-1] < 0.5 * paper[-1]  # the printed rate is not what happens
    assert unit_defects(res.x)[0] < 1e-13


def test_kinematic_law_29_printed_sign_does_not_reach_minus_identity() -> None:
    """Eq. (29) from q_s < 0 (λ = −1): corrected −2k_p log(λx) reaches −Ô; printed
    −2k_p λ log(λx) drives W(λx) up and the translation away."""
    x0 = rb.paper_fig1_start()[1]
    assert x0[0] < 0
    good = rb.simulate_kinematic(x0, 1.5, duration=8.0, dt=1e-3, lam=None)
    assert good.w[-1] < 1e-9 * good.w[0]
    assert rb.double_cover_log_norm(good.x[-1]) < 1e-4 and good.x[-1, 0] < 0
    bad = rb.simulate_kinematic(x0, 1.5, duration=3.0, dt=1e-3, lam=None, printed=True)
    assert np.linalg.norm(dq.dq_translation(bad.x[-1])) > 50 * np.linalg.norm(dq.dq_translation(x0))


def test_kinematic_law_26_from_negative_scalar_takes_the_long_way() -> None:
    """Eq. (26) without λ drives q_s < 0 starts to +Ô, turning by φ0 > π (not 2π − φ0)."""
    x0 = rb.paper_fig1_start()[1]
    phi0 = 2 * math.acos(x0[0])
    res = rb.simulate_kinematic(x0, 1.5, duration=10.0, dt=1e-3, lam=1.0)
    assert res.x[-1, 0] > 1 - 1e-12
    assert rb.rotation_turned(res.x) == pytest.approx(phi0, rel=1e-6)
    assert phi0 > math.pi


def test_swept_area_of_simple_motions() -> None:
    """Raster footprint (0.2 × 0.1 m, 2 mm cells): at rest 0.02 m², a 0.5 m slide along the
    long axis 0.02 + 0.05 m², a half turn in place the disc π(0.1118)² — all within 2 %."""
    cell = 2e-3
    rest = np.stack([rb.se2_pose(0.3, -0.2, 0.4)] * 2)
    area, _mask, _ = rb.swept_area_2d(rest, cell=cell)
    assert area == pytest.approx(0.02, rel=0.02)
    slide = np.stack([rb.se2_pose(0, 0, 0), rb.se2_pose(0.5, 0, 0)])  # ScLERP fills in between
    assert rb.swept_area_2d(slide, cell=cell)[0] == pytest.approx(0.07, rel=0.02)
    turn = np.stack([rb.se2_pose(0, 0, a) for a in np.linspace(0, math.pi, 3)])
    disc = math.pi * (0.25 * (0.2**2 + 0.1**2))
    assert rb.swept_area_2d(turn, cell=cell)[0] == pytest.approx(disc, rel=0.02)


def test_bad_arguments_are_named() -> None:
    law = make_law("dq", 1.0, 1.0)
    with pytest.raises(InvalidPose, match="x0"):
        rb.simulate(law, np.array([1, 0, 0, 0, 0.3, 0, 0, 0.0]), duration=1.0)
    with pytest.raises(InvalidPose, match="real part"):
        rb.project_unit(np.array([0, 0, 0, 0, 1, 0, 0, 0.0]))
    with pytest.raises(InvalidInput, match="dt"):
        rb.simulate(law, rb.IDENTITY, duration=1.0, dt=2.0)
    with pytest.raises(InvalidInput, match="scheme"):
        rb.simulate(law, rb.IDENTITY, duration=1.0, scheme="rk4")
    with pytest.raises(InvalidInput, match="twist0"):
        rb.simulate(law, rb.IDENTITY, np.ones(5), duration=1.0)
