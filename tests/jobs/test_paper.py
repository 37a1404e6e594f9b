"""The paper's §4 claims, reproduced (``dq-taskspace paper``) and the ``rigid`` command.

The ``paper --quick`` run is made once per module (short runs, coarse raster) and its JSON is
checked; the key claims are also asserted directly on the rigid body with the laws/ code.
"""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest

from dq_taskspace.cli import main
from dq_taskspace.geometry import dualquat as dq
from dq_taskspace.laws import make_law
from dq_taskspace.sim import rigid_body as rb

PAPER_X0 = "-0.6628,0.0885,0.2654,0.6946,0.2079,1.9701,0.2111,-0.5300"


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    md = out / "report" / "paper.md"
    rc = main(["paper", "--out", str(out / "figs"), "--md", str(md), "--quick"])
    assert rc == 0
    return out / "figs", md, json.loads((out / "figs" / "paper.json").read_text())


# ----------------------------------------------------------------------------- Fig. 1


def test_fig1_corrected_sign_reaches_minus_identity_printed_sign_does_not() -> None:
    """Eq. (35) from the paper's projected start (q_s0 < 0, λ = −1), k_p = 1.5, k_d = 0.8."""
    _printed, x0, qdot = rb.paper_fig1_start()
    assert qdot == pytest.approx(-0.2756, abs=1e-4)  # the printed pose is not unit
    assert abs(x0[:4] @ x0[4:]) < 1e-15 and abs(np.linalg.norm(x0[:4]) - 1) < 1e-15
    good = rb.simulate(make_law("dq", 1.5, 0.8), x0, duration=40.0, dt=5e-3)
    assert good.x[-1, 0] < -1 + 1e-12  # q_s -> -1
    assert good.log_error_norm[-1] < 1e-5
    # printed sign, λ fixed once (eq. 28): translation diverges, rotation goes to +Ô
    bad = rb.simulate(make_law("dq", 1.5, 0.8, sign="paper", delta=1.0), x0, duration=8.0, dt=5e-3)
    dist = np.linalg.norm(dq.dq_translation(bad.x), axis=1)
    assert dist[-1] > 100 * dist[0]
    assert bad.x[-1, 0] > 0.9
    assert bad.lambda_switches == 0


@pytest.mark.slow
def test_fig1_qs_is_not_monotone(quick_run) -> None:
    """A finding: with ζ = k_d/(2√k_p) = 0.33 the rotation overshoots, q_s rebounds."""
    f1 = quick_run[2]["fig1"]
    assert f1["equilibrium"] == "-" and f1["final_log_norm"] < 1e-5
    assert not f1["qs_monotone"]
    assert f1["qs_first_min"] < -0.99999 and f1["qs_rebound_max"] > -0.97
    # the rebound is the predicted overshoot of the 1-D rotation loop: -cos(0.337 φ0 / 2)
    phi0 = 2 * math.acos(-f1["x0_projected"][0])
    expected = -math.cos(f1["predicted_overshoot_ratio"] * phi0 / 2)
    assert f1["qs_rebound_max"] == pytest.approx(expected, abs=3e-3)
    ps = f1["printed_sign"]
    assert ps["final_distance_m"] > 100 * ps["initial_distance_m"]


# ----------------------------------------------------------------------------- Fig. 2


@pytest.mark.slow
def test_fig2_tracking_error_converges_to_identity(quick_run) -> None:
    f2 = quick_run[2]["fig2"]
    assert f2["equilibrium"] == "+"
    assert f2["final_log_norm"] < 1e-5
    assert f2["final_position_error_m"] < 1e-5
    assert f2["reference_max_coeff_mismatch"] < 1e-4  # the printed q_dl(t) coefficients
    np.testing.assert_allclose(f2["reference_rotation_vector"], [math.pi / 4] * 3, atol=1e-12)


def test_line_reference_is_the_printed_one() -> None:
    ref = rb.paper_line_reference()
    for t in (0.0, 1.0, 7.5):
        x = ref(t).x_d
        np.testing.assert_allclose(x[:4], [0.7775, 0.3631, 0.3631, 0.3631], atol=1e-4)
        np.testing.assert_allclose(x[4:], np.array([-0.1089, 0.0777, 0.0777, 0.0777]) * t,
                                   atol=1e-4 * max(t, 1))  # fmt: skip
        np.testing.assert_allclose(dq.dq_translation(x), [0.2 * t] * 3, atol=1e-12)
        np.testing.assert_allclose(dq.dq_translation_body(x), [0.2 * t] * 3, atol=1e-12)


# ----------------------------------------------------------------------------- Fig. 3 etc.


@pytest.mark.slow
def test_fig3_numbers_and_report(quick_run) -> None:
    figs, md, data = quick_run
    f3 = data["fig3"]
    for name in ("dq", "decoupled", "geodesic"):
        runs = f3["runs"][name]
        assert len(runs) == 4
        for r in runs:
            assert r["swept_area_m2"] > 0.02  # at least the footprint itself
            assert r["path_length_m"] >= 1.0 - 1e-9  # at least the straight distance
        # (1,0)/(−1,0) and (0,1)/(0,−1) are mirror images: equal numbers
        assert runs[0]["swept_area_m2"] == pytest.approx(runs[1]["swept_area_m2"], rel=0.02)
        assert runs[0]["path_length_m"] == pytest.approx(runs[1]["path_length_m"], rel=1e-9)
    # the true double geodesic goes straight from rest: no winding about the goal
    assert f3["summary"]["geodesic"]["winding_rad_total"] < 1e-3
    # every figure exists, is a PNG, and the report embeds it with a working relative path
    text = md.read_text()
    for name in data["figures"].values():
        assert (figs / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    links = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", text)
    assert len(links) >= 5
    for link in links:
        assert (md.parent / link).is_file(), link
    assert "QUICK mode" in text and "does not reproduce" in text


@pytest.mark.parametrize("law", ["dq", "se3"])
def test_small_kp_still_converges(law: str) -> None:
    """k_p = 0.05 from 170° with a twist across 180°: dq converges (the claim) and so does se3
    (the finding: Bullo–Murray's lower bound is not needed in this simulation)."""
    axis = np.array([1.0, 2.0, 2.0]) / 3.0
    a = math.radians(170.0)
    x0 = dq.dq_from_rt(np.concatenate([[math.cos(a / 2)], math.sin(a / 2) * axis]), [0.5, -0.3, 0])
    kp = 0.05
    res = rb.simulate(
        make_law(law, kp, 2 * math.sqrt(kp)), x0, np.concatenate([axis, np.zeros(3)]),
        duration=150.0, dt=2e-2,
    )  # fmt: skip
    assert np.any(res.x[:, 0] * x0[0] < 0)  # crossed the half turn
    assert res.log_error_norm[-1] < 1e-6


@pytest.mark.parametrize("flag", ["--out", "--md"])
def test_paper_unwritable_output_exits_2_before_running(tmp_path, capsys, flag) -> None:
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    argv = ["paper", "--out", str(tmp_path / "ok"), "--quick"]
    if flag == "--out":
        argv[2] = str(blocker / "sub")
    else:
        argv += ["--md", str(blocker / "sub" / "paper.md")]
    assert main(argv) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and flag in lines[0]  # one line, and no progress lines: nothing ran


# ----------------------------------------------------------------------------- rigid CLI


def test_rigid_json_fields(tmp_path, capsys) -> None:
    path = tmp_path / "r.json"
    rc = main(["rigid", f"--x0={PAPER_X0}", "--duration", "40", "--dt", "0.005",
               "--json", str(path)])  # fmt: skip
    assert rc == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "warning" in err[0] and "--x0" in err[0] and "projected" in err[0]
    d = json.loads(path.read_text())
    for key in ("final_dq", "final_log_norm", "equilibrium", "converged", "path_length_m",
                "rotation_angle_rad", "lambda_switches", "t", "dq"):  # fmt: skip
        assert key in d
    assert d["converged"] is True and d["equilibrium"] == "-"
    assert len(d["final_dq"]) == 8 and len(d["t"]) == len(d["dq"]) <= 501
    assert d["t"][-1] == pytest.approx(40.0)


def test_rigid_line_reference(capsys) -> None:
    rc = main(["rigid", "--reference", "line", "--duration", "40", "--dt", "0.01", "--json", "-"])
    assert rc == 0
    d = json.loads(capsys.readouterr().out)
    assert d["equilibrium"] == "+" and d["converged"]


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--x0", "0,0,0,0,1,0,0,0"], "--x0"),
        (["--x0", "1,0,0"], "--x0"),
        (["--x0", "1,0,0,0,nan,0,0,0"], "--x0"),
        (["--twist0", "1,2,3"], "--twist0"),
        (["--target", "0,0,0,0,0,0,0,0"], "--target"),
        (["--kp", "-1"], "--kp"),
        (["--kd", "1,2"], "--kd"),
        (["--duration", "0"], "--duration"),
        (["--dt", "2", "--duration", "1"], "--dt"),
        (["--law", "pid"], "--law"),
        (["--target", "1,0,0,0,0,0,0,0", "--reference", "line"], "--reference"),
        (["--duration", "0.01", "--json", "/"], "--json"),
    ],
)
def test_rigid_bad_input_exits_2_with_one_line(argv, needle, capsys) -> None:
    try:
        rc = main(["rigid", *argv])
    except SystemExit as exc:  # argparse usage errors
        rc = exc.code
    assert rc == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert needle in lines[0]
    assert "Traceback" not in captured.err
