"""Linearisation and stability (:mod:`unicycle_xval.analysis.linearise`): the analytic reference and its ZOH, every engine
within its derived bar, MuJoCo's own finite differences, paper vs lagrange, a deliberately wrong engine, the
closed loop and its margins, the command line, the LQR gain and controller."""

from __future__ import annotations

import functools
import json
import math
import warnings
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pytest
import scipy.integrate
import scipy.linalg

from unicycle_xval.analysis import closedloop, jacobians, linear, lqr, regions
from unicycle_xval.cli.linearise import main
from unicycle_xval.core.dynamics import AnalyticModel
from unicycle_xval.core.params import DEFAULT
from unicycle_xval.integrations.pytest_plugin import require
from unicycle_xval.core.simulators import SIMULATORS, available, make_plant

KEYS = jacobians.all_keys()
CTRL = DEFAULT.controller
H = CTRL.dt


def control_module():
    """python-control: a test dependency (skip where missing, fail under CI)."""
    return require("control", "python-control is not installed (pip install -e '.[test]')")


@functools.cache
def linearised(name: str, mf_factor: float = 1.0) -> dict:
    """Every case of ``name`` (built with mf x ``mf_factor``) against the true reference, once per session."""
    params = DEFAULT if mf_factor == 1.0 else DEFAULT.replace(plant={"mf": DEFAULT.plant.mf * mf_factor})
    return jacobians.linearise_simulator(name, params, reference_params=DEFAULT)


def needs(name: str) -> None:
    from conftest import require_that

    why = available(name)
    require_that(why is None, what=f"simulator {name!r} ({why})")


# --- the analytic reference -------------------------------------------------------------------------------------

@pytest.mark.parametrize("key", KEYS)
def test_the_zoh_of_the_analytic_model_is_the_analytic_plant_to_1e_8(key):
    """lagrange's exact ZOH against central differences of its own RK4 plant through the plant contract."""
    case, eq = linear.split_key(key)
    A_ref, B_ref = linear.reference(DEFAULT, case, eq)
    with make_plant("lagrange", DEFAULT) as plant:
        A, B = jacobians.finite_difference(plant, case, linear.EQUILIBRIA[eq], jacobians.perturbation("lagrange"), DEFAULT)
    a, b = linear.row_errors(A, B, A_ref, B_ref, case, DEFAULT)
    assert np.max(a) < 1e-8 and np.max(b) < 1e-8, (a, b)
    assert np.allclose(B, B_ref, rtol=1e-7, atol=0)  # B entry by entry too (A's small entries, e.g.
    # A[phi, theta_dot] = 5e-8, sit under the float spacing of phi near pi: rows, not entries, are compared)


@pytest.mark.parametrize("kind", ["lagrange", "paper"])
@pytest.mark.parametrize("case", list(linear.CASES))
@pytest.mark.parametrize("phi_deg", [0.0, 20.0, 180.0])
def test_the_continuous_linearisation_is_the_model_differentiated(kind, case, phi_deg):
    """A_c, B_c against central differences of AnalyticModel.derivative at the (trimmed) equilibrium."""
    c = linear.CASES[case]
    phi0 = math.radians(phi_deg)
    if c.actuation == "motor" and phi_deg == 20.0:
        with pytest.raises(ValueError, match="no equilibrium"):
            linear.continuous(DEFAULT, case, phi0, kind=kind)
        return
    model = AnalyticModel(DEFAULT.plant, kind)
    tau0 = -DEFAULT.plant.mf * DEFAULT.plant.rf * DEFAULT.plant.g * math.sin(phi0)

    def f(x, tau):
        state = np.array([0.0, x[0], 0.0, x[1]]) if c.clamped else np.asarray(x)
        d = model.derivative(state, tau, actuation=c.actuation, clamped=c.clamped)
        return np.array([d[1], d[3]]) if c.clamped else d

    x0 = np.zeros(c.n)
    x0[c.phi_index] = phi0
    assert np.max(np.abs(f(x0, tau0))) < 1e-12  # an equilibrium
    eps = 1e-6
    A = np.column_stack([(f(x0 + e, tau0) - f(x0 - e, tau0)) / (2 * eps) for e in eps * np.eye(c.n)])
    B = (f(x0, tau0 + eps) - f(x0, tau0 - eps)) / (2 * eps)
    A_c, B_c = linear.continuous(DEFAULT, case, phi0, kind=kind)
    assert np.allclose(A_c, A, rtol=1e-7, atol=1e-8) and np.allclose(B_c, B, rtol=1e-7, atol=1e-8)


def test_the_zoh_is_the_closed_form():
    """expm of the augmented matrix against closed forms: clamped (2 x 2), Sylvester's formula for exp(A h) and
    A^-1 (exp(A h) - I) B; free (A singular: the wheel angle), exp(A h) by eigenvectors and the integral of
    exp(A s) B by quadrature."""
    for eq in linear.EQUILIBRIA:
        A, B = linear.continuous(DEFAULT, "clamped", linear.EQUILIBRIA[eq])
        l1, l2 = np.linalg.eigvals(A)
        e1, e2 = np.exp(l1 * H), np.exp(l2 * H)
        expAh = ((l1 * e2 - l2 * e1) * np.eye(2) + (e1 - e2) * A) / (l1 - l2)
        Ad, Bd = linear.zoh(A, B, H)
        assert np.allclose(Ad, expAh.real, rtol=1e-13, atol=1e-15)
        assert np.allclose(Bd, np.linalg.solve(A, (expAh.real - np.eye(2)) @ B), rtol=1e-10, atol=1e-16)
        for case in ("free-paper", "free-motor"):
            A, B = linear.continuous(DEFAULT, case, linear.EQUILIBRIA[eq])
            w, V = np.linalg.eig(A)
            Ad, Bd = linear.zoh(A, B, H)
            assert np.allclose(Ad, (V @ np.diag(np.exp(w * H)) @ np.linalg.inv(V)).real, rtol=1e-12, atol=1e-14)
            integral, _ = scipy.integrate.quad_vec(lambda s: scipy.linalg.expm(A * s) @ B, 0.0, H, epsabs=1e-18,
                                                   epsrel=1e-13)
            assert np.allclose(Bd, integral, rtol=1e-10, atol=1e-18)


# --- every engine against the reference ---------------------------------------------------------------------

@pytest.mark.parametrize("name", list(SIMULATORS))
def test_every_engine_is_within_its_bar(name):
    """Each simulator, each case at both equilibria: within the bar derived from its own step refinement, finite
    difference and reset (or flagged where that is expected: the ablation on the ground)."""
    needs(name)
    r = linearised(name)
    for key in KEYS:
        entry, check = r["results"][key], r["checks"][key]
        assert entry["verdict"] == check["expected"], (key, entry["verdict"], check)
        if check["expected"] == "agree":
            assert check["worst_err_over_bar"] <= 1.0
            assert all(b < jacobians.CEILING for b in check["A_bar"] + check["B_bar"]), (key, check)
        assert (entry["equilibrium"] == "hanging") == key.endswith("/hanging")
        n = linear.CASES[linear.split_key(key)[0]].n
        assert np.shape(entry["A"]) == (n, n) and np.shape(entry["B"]) == (n, 1)


def test_the_bars_follow_the_order_of_a_first_order_engine():
    """A first-order engine (Pymunk, 10 steps per interval) puts the input's effect on the angles 1/n too high:
    its error is ~10 % there and its own Richardson estimate (its twin at 5 x the step: 2 steps, 50 % off, exactly
    first order) says so, so the bar is 3x it."""
    needs("pymunk")
    check = linearised("pymunk")["checks"]["free-paper"]
    assert check["order"] == 1 and check["ratio"] == 5.0
    assert check["B_block_err"][0] == pytest.approx(0.1, rel=0.05)
    assert check["B_step"][0] == pytest.approx(check["B_block_err"][0], rel=0.05)
    assert check["B_block_err"][1] < 1e-3  # the rates: O(h_engine)


def test_mujoco_agrees_with_its_own_transition_fd():
    """mujoco.mjd_transitionFD (implicitfast), projected into minimal coordinates, against the plant-contract
    finite differences of the same model; the soft rolling equality adds two fast stable modes of its own."""
    needs("mujoco")
    up = jacobians.mujoco_transition_check("mujoco", DEFAULT, equilibrium="upright")
    assert up["A_rel_err"] < 1e-6 and up["B_rel_err"] < 1e-9, up
    assert len(up["full_eigenvalues"]) == 6 and len(up["constraint_modes"]) == 2
    assert all(math.hypot(*z) < 0.5 for z in up["constraint_modes"])
    down = jacobians.mujoco_transition_check("mujoco", DEFAULT, equilibrium="hanging")
    assert down["A_rel_err"] < 1e-4 and down["B_rel_err"] < 1e-3, down  # float spacing near pi (TRANSITION_EPS)
    with pytest.raises(Exception, match="(?i)rk4|integrator"):  # why implicitfast
        import mujoco

        with make_plant("mujoco", DEFAULT) as plant:
            plant.reset([0, 0, 0, 0], clamped=False, actuation="motor")
            m = plant.model
            mujoco.mjd_transitionFD(m, plant.data, 1e-6, True, np.zeros((2 * m.nv, 2 * m.nv)),
                                    np.zeros((2 * m.nv, m.nu)), None, None)


def test_paper_and_lagrange_agree_at_upright_and_differ_as_sin2():
    r_p, r_l = linearised("paper"), linearised("lagrange")
    for key in KEYS:
        assert r_p["results"][key]["verdict"] == "agree"
        a, b = linear.row_errors(np.array(r_p["results"][key]["A"]), np.array(r_p["results"][key]["B"])[:, 0],
                              np.array(r_l["results"][key]["A"]), np.array(r_l["results"][key]["B"])[:, 0],
                              linear.split_key(key)[0], DEFAULT)
        assert np.max(a) < 1e-9 and np.max(b) < 1e-9  # the plants' maps, not only their verdicts
    rows = linear.paper_vs_lagrange(DEFAULT, (0.0, 1.0, 2.0, 5.0, 10.0, 30.0))
    assert rows[0]["rel_diff"] == 0.0
    ratios = [r["over_sin2"] for r in rows[1:]]
    assert max(ratios[:4]) / min(ratios[:4]) < 1.03  # grows as sin^2 phi at small angles
    assert rows[-1]["rel_diff"] > 0.1  # and is large at 30 deg


@pytest.mark.parametrize("name", ["mujoco", "pybullet", "pymunk", "drake"])
def test_a_five_percent_heavier_frame_is_flagged(name):
    needs(name)
    r = linearised(name, 1.05)
    for key in KEYS:
        assert r["results"][key]["verdict"] == "flagged", key
        assert r["checks"][key]["worst_err_over_bar"] > 5.0, (key, r["checks"][key]["worst_err_over_bar"])


# --- the closed loop -----------------------------------------------------------------------------------------

@pytest.mark.parametrize("case", list(linear.CASES))
def test_the_table3_loop_of_lagrange_is_stable_with_finite_margins(case):
    A, B = linear.reference(DEFAULT, case)
    c = linear.CASES[case]
    Phi = closedloop.closed_loop(A, B, CTRL, case)
    assert Phi.shape == (c.n + 2,) * 2
    w, V = np.linalg.eig(Phi)
    at_one = np.abs(w - 1.0) < 1e-12
    if c.clamped:
        assert not at_one.any()
    else:  # the wheel angle: z = 1 exactly, eigenvector theta alone
        assert at_one.sum() == 1
        v = np.abs(V[:, at_one][:, 0])
        assert v[0] == pytest.approx(1.0) and np.all(v[1:] < 1e-9)
    assert np.all(np.abs(w[~at_one]) < 1.0)
    assert closedloop.spectral_radius(A, B, CTRL, case) < 1.0
    m = closedloop.margins(A, B, CTRL, case)
    for key in ("gain_margin", "phase_margin_deg", "delay_margin_s"):
        assert m[key] is not None and math.isfinite(m[key]) and m[key] > 0, (key, m)
    assert 1.0 < m["gain_margin"] and 0.0 < m["gain_margin_low"] < 1.0
    # the lower gain margin is the static condition Kp k_t > mf rf g
    p = DEFAULT.plant
    assert m["gain_margin_low"] == pytest.approx(p.mf * p.rf * p.g / (CTRL.Kp * CTRL.torque_per_volt), rel=1e-6)
    # the gain margins bound the stable range of the loop gain
    for k, stable in ((m["gain_margin"] * 0.999, True), (m["gain_margin"] * 1.001, False),
                      (m["gain_margin_low"] * 1.001, True), (m["gain_margin_low"] * 0.999, False)):
        assert (closedloop.spectral_radius(A, B, CTRL, case, gain=k) < 1.0) == stable
    # whole samples of delay: stable just under the delay margin, unstable just over it
    d = int(m["delay_margin_s"] / H)
    assert closedloop.spectral_radius(A, B, CTRL, case, delay_samples=d) < 1.0
    assert closedloop.spectral_radius(A, B, CTRL, case, delay_samples=d + 1) > 1.0
    # s = ln(z)/h, natural frequency and damping ratio
    for pole in closedloop.pole_summary(closedloop.poles(A, B, CTRL, case), H):
        if pole["zeta"] is not None:
            s = complex(pole["s_re"], pole["s_im"])
            assert np.exp(s * H) == pytest.approx(complex(pole["z_re"], pole["z_im"]), abs=1e-12)
            assert -1e-9 <= pole["zeta"] <= 1.0 + 1e-12


@pytest.mark.parametrize("case", list(linear.CASES))
def test_the_margins_agree_with_python_control(case):
    control = control_module()
    A, B = linear.reference(DEFAULT, case)
    c = linear.CASES[case]
    keep = slice(0, None) if c.clamped else slice(1, None)
    Ar, Br = A[keep, keep], B[keep]
    C = np.zeros((1, Ar.shape[0]))
    C[0, c.phi_index - (0 if c.clamped else 1)] = 1.0
    a, b, kt = closedloop._gains(CTRL)
    pd = control.tf([kt * (CTRL.Kp + b), -kt * (CTRL.Kp * a + b)], [1.0, -a], H)
    loop = pd * control.tf(control.ss(Ar, Br[:, None], C, 0.0, H))
    with warnings.catch_warnings():  # its note that it falls back to the frequency-response method
        warnings.simplefilter("ignore", UserWarning)
        gm, pm, _, _, wgc, _ = control.stability_margins(loop)
    m = closedloop.margins(A, B, CTRL, case)
    assert m["gain_margin"] == pytest.approx(gm, rel=1e-6)
    assert m["phase_margin_deg"] == pytest.approx(pm, rel=1e-6)
    assert m["crossover_rad_s"] == pytest.approx([wgc], rel=1e-6)
    cl = control.poles(control.feedback(loop, 1))
    ours = closedloop.poles(A, B, CTRL, case)
    ours = ours[(np.abs(ours) > 1e-9) & (np.abs(ours - 1.0) > 1e-12)]  # less the structural z = 0 and z = 1
    assert np.sort_complex(ours) == pytest.approx(np.sort_complex(cl), abs=1e-8)  # polynomial roots


def test_the_stability_region_is_the_same_on_a_process_pool():
    lins = {"lagrange": {c: linear.reference(DEFAULT, c) for c in linear.CASES}}
    kps, tds = np.geomspace(30, 3e5, 6), np.geomspace(1e-4, 10, 5)
    serial = regions.stability_region(lins, CTRL, kps, tds)
    with ProcessPoolExecutor(max_workers=2) as pool:
        parallel = regions.stability_region(lins, CTRL, kps, tds, executor=pool)
    for c in linear.CASES:
        assert np.array_equal(serial["lagrange"][c], parallel["lagrange"][c])
        rho = serial["lagrange"][c]
        assert rho.shape == (6, 5)
        assert np.all(rho[0] > 1.0)  # Kp = 30 V/rad: under the static edge (Kp k_t < mf rf g)
        assert rho[2, 2] < 1.0  # Kp ~ 1e3, Td ~ 3e-2: stable
        assert rho[-1, -1] > 1.0  # Kp 3e5, Td 10 s: past the high-gain edge


def test_the_recovery_angle_is_the_saturated_motor_against_gravity():
    """Clamped rig, Table 1: the saturated 30 N m lifts the frame from up to asin(30 / (mf rf g)) = 42.8 deg;
    at 85 kg the Table 3 loop is unstable (Kp k_t < mf rf g) and recovers from nothing."""
    p = DEFAULT.plant
    hold = math.degrees(math.asin(CTRL.tau_full_scale / (p.mf * p.rf * p.g)))
    angle = closedloop.recovery_angle(DEFAULT, "clamped", resolution_deg=0.2)
    assert hold - 0.5 < angle <= hold
    heavy = DEFAULT.replace(plant={"mf": 85.0})
    assert closedloop.recovery_angle(heavy, "clamped", resolution_deg=1.0) == 0.0


# --- the command line ----------------------------------------------------------------------------------------

def test_the_cli_writes_the_documented_file(tmp_path, capsys):
    out = tmp_path / "lin"
    rc = main(["--simulator", "lagrange", "--simulator", "pymunk", "--out", str(out), "--grid", "5", "--mf",
               "15,85", "--no-recovery", "--along-states", "2", "--quiet"])
    assert rc == 0, capsys.readouterr().err
    data = json.loads((out / "linearisation.json").read_text(encoding="utf-8"))
    assert {"h_s", "params", "results", "stability", "along", "portability"} <= set(data)
    assert len(data["portability"]["cells"]) == 4 and (out / "portability.png").stat().st_size > 0
    assert data["h_s"] == H and data["params"] == DEFAULT.as_dict()
    assert set(data["results"]) == {"lagrange", "pymunk"}
    closed = {"closed_loop_poles", "gain_margin", "phase_margin_deg", "delay_margin_s", "pole_max_abs_err"}
    for sim, cases in data["results"].items():
        assert set(cases) == set(KEYS)
        for key, e in cases.items():
            base = {"equilibrium", "A", "B", "A_rel_err", "B_rel_err", "verdict"}
            if key.endswith("/hanging"):
                assert set(e) == base and e["equilibrium"] == "hanging"
            else:
                assert set(e) == base | closed and e["equilibrium"] == "upright"
                assert len(e["closed_loop_poles"]) == linear.CASES[key].n + 2
                assert all(len(p) == 2 for p in e["closed_loop_poles"])
            assert e["verdict"] in ("agree", "flagged", "failed")
    assert data["stability"]["mf"]["mf_kg"] == [15.0, 85.0]
    assert len(data["stability"]["grid"]["Kp"]) == 5
    for name in ("poles.png", "stability.png", "linearisation.md"):
        assert (out / name).stat().st_size > 0
    md = (out / "linearisation.md").read_text(encoding="utf-8")
    assert "![closed-loop poles](poles.png)" in md and "](stability.png)" in md and "| `pymunk` |" in md


@pytest.mark.parametrize("argv, message", [
    (["--simulator", "nope"], "--simulator: unknown simulator 'nope'"),
    (["--mf", "15,x"], "--mf: expected comma-separated masses"),
    (["--mf", "-1"], "--mf: every mass must be"),
    (["--grid", "1"], "--grid: must be a whole number >= 2"),
    (["--params", "/no/such/file.toml"], "parameter file not found"),
])
def test_the_cli_refuses_bad_input_in_one_line(argv, message, capsys, tmp_path):
    assert main([*argv, "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1
    assert not (tmp_path / "x").exists()


def test_an_unexpected_verdict_exits_1(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(jacobians, "expected_verdict", lambda sim, case: ("flagged", "a test's expectation"))
    rc = main(["--simulator", "lagrange", "--out", str(tmp_path), "--grid", "3", "--mf", "15", "--no-recovery",
               "--along-states", "0", "--no-portability", "--quiet"])
    assert rc == 1 and "UNEXPECTED" in capsys.readouterr().out


# --- LQR -------------------------------------------------------------------------------------------------------

def test_the_lqr_gain_stabilises_the_linearisation():
    K = lqr.lqr_gain(DEFAULT)
    assert K.shape == (1, 4)
    A, B = linear.reference(DEFAULT, "free-motor")
    assert np.max(np.abs(np.linalg.eigvals(A - np.outer(B, K)))) < 1.0


def test_the_lqr_gain_is_python_controls_dlqr():
    control = control_module()
    K = lqr.lqr_gain(DEFAULT)
    A, B = linear.reference(DEFAULT, "free-motor")
    Q, R = lqr.lqr_weights(DEFAULT)
    K_c, _, _ = control.dlqr(A, B[:, None], Q, R)
    assert K == pytest.approx(np.asarray(K_c), rel=1e-8)


def test_the_lqr_controller_holds_the_lagrange_plant_upright_from_10_deg():
    """From 10 deg, motor actuation, the loop of loop.simulate (sense, compute, act, step) for 10 s: upright, and
    the wheel back near where it started (its slowest pair, s = -0.49 +- 0.39j, takes a few seconds)."""
    ctrl = lqr.LQRController(DEFAULT)
    with pytest.raises(TypeError, match="update_state"):
        ctrl.update(0.1)
    phis, us = [], []
    with make_plant("lagrange", DEFAULT) as plant:
        plant.reset([0.0, math.radians(10.0), 0.0, 0.0], clamped=False, actuation="motor")
        ctrl.reset(math.radians(10.0))
        for _ in range(10_000):
            state = plant.observe().state
            u, tau = ctrl.update_state(state)
            assert abs(u) <= CTRL.u_max and tau == pytest.approx(u * CTRL.torque_per_volt)
            phis.append(state[1])
            us.append(u)
            plant.advance(tau)
        final = plant.observe().state
    assert max(abs(p) for p in phis) <= math.radians(10.0) + 1e-12
    assert max(abs(p) for p in phis[2000:]) < math.radians(1.5)  # upright within 2 s
    assert abs(final[1]) < math.radians(0.05) and abs(final[3]) < 1e-3
    assert abs(final[0] * DEFAULT.plant.rw) < 0.01 and abs(final[2]) < 0.01  # the wheel back and at rest
    assert max(abs(u) for u in us) == pytest.approx(CTRL.u_max)  # from 10 deg it starts saturated


def test_a_wrong_gain_is_refused():
    with pytest.raises(ValueError, match="K: must be 1 x 4"):
        lqr.LQRController(DEFAULT, K=np.ones(3))


def test_the_stability_study_scales_with_the_unicycle():
    """Table 1's grid and frame masses on Table 1; on a unicycle a sixth as heavy with half the motor, the masses
    are the same multiples of its frame, and the Kp axis moves with its static edge mf rf g / k_t (checked by hand
    here: the least Kp at which the linearised clamped loop is statically stable)."""
    assert regions.scaled_mf_values(DEFAULT) == regions.MF_VALUES
    assert regions.scaled_kp_axis(DEFAULT) == regions.KP_AXIS and regions.scaled_td_axis(DEFAULT) == regions.TD_AXIS
    small = DEFAULT.replace(plant={"mf": 2.5}, controller={"tau_full_scale": 15.0, "rate_hz": 500.0})
    assert regions.scaled_mf_values(small) == pytest.approx([m * 2.5 / 15.0 for m in regions.MF_VALUES])
    edge = 2.5 * DEFAULT.plant.rf * DEFAULT.plant.g / (15.0 / 100.0)  # V/rad
    lo, hi, n = regions.scaled_kp_axis(small)
    assert lo < edge < hi and lo == pytest.approx(30.0 * edge / 147.15) and n == regions.KP_AXIS[2]
    assert regions.scaled_td_axis(small)[:2] == pytest.approx((2e-4, 20.0))  # with the 2 ms control interval


def test_a_hub_with_dry_friction_is_linearised_as_the_viscous_plant():
    """The hub's dry friction sticks at rest: the engines are linearised without it (and its cogging), as the
    smooth reference is, so lagrange agrees with its own linear model (it was flagged at 1e8 x its bar)."""
    from unicycle_xval.analysis import linearise as lin

    sticky = DEFAULT.replace(plant={"hub_coulomb_Nm": 5.0, "hub_static_Nm": 5.0, "cogging_Nm": 3.0})
    result = lin.linearise(["lagrange"], sticky, kp_axis=(30.0, 3e5, 2), td_axis=(1e-4, 10.0, 2), mf_values=[15.0],
                           recovery=False)
    assert result["checks"]["viscous"] is True
    assert {e["verdict"] for e in result["results"]["lagrange"].values()} == {"agree"}
    assert lin.unexpected(result) == []
