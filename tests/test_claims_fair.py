"""The paper's claims judged fairly (issue 27): no verdict built into its own scenario, each claim's numbers checked
against an expectation computed here by another route (a closed form, a direct reading of the run, the compare
pipeline's own runs), and each verdict shown to change when the physics does (a mutant plant or parameter)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from unicycle_xval.analysis.linear import continuous, damping_ratio
from unicycle_xval.core.params import DEFAULT
from unicycle_xval.judge.compare import compare
from unicycle_xval.judge.metrics import scenario_figures
from unicycle_xval.studies import study
from unicycle_xval.studies.claims import paper_claims

FIGS = ["fig7-open-loop", "fig8-closed-loop", "fig10-open-loop-clamped", "fig13-clamped-15deg",
        "fig14-clamped-30deg", "fig14-imu-delay"]


def _run(params=DEFAULT, scenarios=FIGS):
    return compare(scenarios, ["paper"], params=params)


@pytest.fixture(scope="module")
def table1():
    return _run()


def _claim(comparison, cid, **kwargs):
    (c,) = paper_claims(comparison, only=[cid], **kwargs)
    return c


def _detail(claim, start):
    return next(d["values"] for d in claim["details"] if d["quantity"].startswith(start))


# --- Fig. 7 ------------------------------------------------------------------------------------------------------
def test_friction_observable_is_mixed_and_the_linearisation_agrees(table1):
    c = _claim(table1, "fig7-friction-observable")
    assert c["verdict"] == "mixed"  # mu_phi shows in x; mu_theta barely in phi (the sentence's pairing)
    on_phi = {"mu_phi": None, "mu_theta": None}
    base = damping_ratio(continuous(DEFAULT, "free-paper", math.pi)[0])[0]
    for key in on_phi:  # by another route: the hanging mode's damping ratio with the friction removed
        z = damping_ratio(continuous(DEFAULT.replace(plant={key: 0.0}), "free-paper", math.pi)[0])[0]
        on_phi[key] = abs(base - z) / base
    assert on_phi["mu_phi"] > 0.5 > 0.10 > on_phi["mu_theta"]
    assert c["values"]["translational μθ on φ"] < 0.10 < c["values"]["rotational μφ on x"]


def test_friction_observable_holds_with_ten_times_the_rolling_resistance():
    heavy = DEFAULT.replace(plant={"mu_theta": 10 * DEFAULT.plant.mu_theta})
    c = _claim(_run(heavy, ["fig7-open-loop"]), "fig7-friction-observable")
    assert c["verdict"] == "holds" and c["values"]["translational μθ on φ"] > 0.10


def test_the_frame_moves_whilst_resting_and_not_on_a_wheel_too_heavy_to_roll(table1):
    c = _claim(table1, "fig7-moves-whilst-resting")
    ref = table1.references["fig7-open-loop"]
    assert c["verdict"] == "holds"
    assert c["values"]["lagrange"] == pytest.approx(1e3 * DEFAULT.plant.rw * np.max(np.abs(ref.state[:, 0])))
    heavy = DEFAULT.replace(plant={"mw": 100 * DEFAULT.plant.mw, "Iw": 100 * DEFAULT.plant.Iw})
    assert _claim(_run(heavy, ["fig7-open-loop"]), "fig7-moves-whilst-resting")["verdict"] == "contradicted"


# --- Fig. 8 ------------------------------------------------------------------------------------------------------
def test_the_control_signal_increases_to_small_values(table1):
    c = _claim(table1, "fig8-control-increases")
    u, t = table1.references["fig8-closed-loop"].u, table1.references["fig8-closed-loop"].t
    assert c["verdict"] == "holds" and c["values"]["lagrange"] == pytest.approx(np.max(np.abs(u[t >= 1.0])))
    assert u[0] == -DEFAULT.controller.u_max and np.max(np.abs(u[t >= 1.0])) < 0.1 * DEFAULT.controller.u_max


def test_the_control_signal_claim_flips_when_the_loop_rings_or_saturates_again():
    """A derivative filter far too slow (Tf = 0.2 s): the signal never saturates again but still swings by a
    fifth of its range after the first second (mixed); a gain three times Table 3's with that filter: it
    swings from limit to limit (contradicted)."""
    slow = _claim(_run(DEFAULT.replace(controller={"Tf": 0.2}), ["fig8-closed-loop"]), "fig8-control-increases")
    assert slow["verdict"] == "mixed" and [r["holds"] for r in slow["robustness"]] == [False, True]
    wild = DEFAULT.replace(controller={"Kp": 2500.0, "Td": 0.3, "Tf": 0.1})
    c = _claim(_run(wild, ["fig8-closed-loop"]), "fig8-control-increases")
    assert c["verdict"] == "contradicted" and _detail(c, "samples at the limit")["lagrange"] > 10


# --- Fig. 10 -----------------------------------------------------------------------------------------------------
def test_fig10_holds_when_clamping_changes_nothing():
    """A wheel a hundred times heavier hardly rolls free either: clamped and free coincide by every measure."""
    heavy = DEFAULT.replace(plant={"mw": 100 * DEFAULT.plant.mw, "Iw": 100 * DEFAULT.plant.Iw})
    c = _claim(_run(heavy, ["fig7-open-loop", "fig10-open-loop-clamped"]), "fig10-little-difference")
    assert c["verdict"] == "holds" and all(r["holds"] for r in c["robustness"])


# --- Figs. 13-14 and the experiments -----------------------------------------------------------------------------
def test_the_clamped_loops_are_fast_and_smooth_and_not_with_a_tenth_of_the_derivative(table1):
    c = _claim(table1, "clamped-fast-smooth")
    assert c["verdict"] == "holds"
    for sc in ("fig13-clamped-15deg", "fig14-clamped-30deg"):  # settling read directly off the run
        ref = table1.references[sc]
        tilt = abs(table1.scenarios[sc].phi0_rad)
        outside = np.nonzero(np.abs(ref.phi) > 0.02 * tilt)[0]
        assert c["values"][sc] == pytest.approx(ref.t[outside[-1] + 1]) and c["values"][sc] < 1.0
    weak = DEFAULT.replace(controller={"Td": 0.02})
    assert _claim(_run(weak, ["fig13-clamped-15deg", "fig14-clamped-30deg"]),
                  "clamped-fast-smooth")["verdict"] == "contradicted"


def test_the_motor_saturates_in_every_case_unless_the_dac_range_is_wide(table1):
    c = _claim(table1, "motor-saturates-all-cases")
    assert c["verdict"] == "holds"
    assert DEFAULT.controller.Kp * math.radians(15) > DEFAULT.controller.u_max  # the closed form: Kp phi0 > u_max
    ref = table1.references["fig14-clamped-30deg"]
    assert c["values"]["lagrange"] == pytest.approx(np.count_nonzero(np.abs(ref.u) >= 100.0) * 1e-3)
    wide = DEFAULT.replace(controller={"u_max": 1e4, "tau_full_scale": 3e3})  # the same torque per volt
    assert _claim(_run(wide, ["fig13-clamped-15deg", "fig14-clamped-30deg"]),
                  "motor-saturates-all-cases")["verdict"] == "contradicted"


def test_the_saturated_torque_lifts_the_frame_up_to_its_static_limit(table1):
    c = _claim(table1, "saturated-torque-lifts-frame")
    p = DEFAULT.plant
    static = math.degrees(math.asin(DEFAULT.controller.tau_full_scale / (p.mf * p.g * p.rf)))
    assert c["verdict"] == "holds" and c["values"]["lagrange"] == pytest.approx(static, abs=0.2)
    weak = DEFAULT.replace(controller={"tau_full_scale": 15.0})  # static limit asin(15 / 44.1) = 19.9 deg
    assert _claim(_run(weak, ["fig13-clamped-15deg", "fig14-clamped-30deg"]),
                  "saturated-torque-lifts-frame")["verdict"] == "contradicted"


def test_riding_with_these_gains_is_not_checkable_and_a_passive_rider_unstable_from_the_static_edge(table1):
    c = _claim(table1, "ridden-with-these-gains")
    ctrl, p = DEFAULT.controller, DEFAULT.plant
    edge = ctrl.Kp * ctrl.torque_per_volt / (p.rf * p.g)  # by hand: Kp k_t = mf rf g
    assert c["verdict"] == "not checkable" and c["values"]["unstable from"] == pytest.approx(edge, rel=5e-3)
    assert "cannot sit still" in c["explanation"]
    stiff = DEFAULT.replace(controller={"Kp": 2 * ctrl.Kp})
    c = _claim(_run(stiff, ["fig8-closed-loop"]), "ridden-with-these-gains")
    assert c["values"]["unstable from"] > c["values"]["frame + a heavy rider"] and "would do" in c["explanation"]


def test_the_rider_claim_weighs_every_measure_its_sentence_names(table1):
    c = _claim(table1, "rider-mass-improves-stability", recovery=False)
    assert c["verdict"] == "mixed"
    readings = {r["reading"].split(":")[0]: r["holds"] for r in c["robustness"]}
    assert readings["delay margin"] and not readings["lower gain margin"]
    ctrl, p = DEFAULT.controller, DEFAULT.plant
    edge = ctrl.Kp * ctrl.torque_per_volt / (p.rf * p.g)
    assert _detail(c, "least frame mass")[""] == pytest.approx(edge, rel=5e-3)
    margins = _detail(c, "delay margin")
    assert margins["mf = 15 kg"] == pytest.approx(study.linear_delay_margin(DEFAULT))


def test_the_rider_claim_is_contradicted_when_the_loop_is_unstable_at_every_rider():
    """Gains at the static edge of the bare frame (Kp k_t = 1.05 mf rf g): any rider makes the loop unstable, so
    no measure can be compared and stability itself is lost."""
    p = DEFAULT.plant
    kp = 1.05 * p.mf * p.rf * p.g / DEFAULT.controller.torque_per_volt
    c = _claim(_run(DEFAULT.replace(controller={"Kp": kp}), ["fig8-closed-loop"]), "rider-mass-improves-stability",
               recovery=False)
    assert c["verdict"] == "contradicted"


# --- Sec. 7.2: the delay, the IMU, cogging, the hub's friction ---------------------------------------------------
def test_the_delay_adds_overshoot_and_the_sweep_agrees_with_the_compare_run(table1):
    c = _claim(table1, "delay-adds-overshoot")
    assert c["verdict"] == "holds"
    # by another route: the compare pipeline's own fig14-imu-delay run (300 Hz, 5 ms) gives the 5 ms point
    delayed = table1.references["fig14-imu-delay"]
    sc = table1.scenarios["fig14-imu-delay"]
    assert c["values"]["5.0 ms"] == pytest.approx(
        scenario_figures(delayed, sc, sc.params_for(DEFAULT))["peak_overshoot_deg"], rel=1e-9)
    # the sweep stops near the linearisation's delay margin
    reach = _detail(c, "delay at which")
    assert reach["2x"] < 1e3 * study.linear_delay_margin(DEFAULT)


def test_the_delay_claim_is_not_significant_with_a_weaker_derivative():
    c = _claim(_run(DEFAULT.replace(controller={"Td": 0.02}), ["fig14-clamped-30deg"]), "delay-adds-overshoot")
    assert c["verdict"] == "mixed" and not c["robustness"][0]["holds"]


def test_the_imu_sampling_alone_is_not_the_cause_unless_it_were_ten_times_slower(table1, monkeypatch):
    c = _claim(table1, "imu-300hz-delay-source")
    assert c["verdict"] == "contradicted" and c["values"]["300 Hz"] == pytest.approx(c["values"]["ideal"], rel=0.05)
    # its half sample period is far below the delay that doubles the overshoot
    assert 0.5e3 / 300 < _detail(_claim(table1, "delay-adds-overshoot"), "delay at which")["2x"]
    monkeypatch.setattr(study, "IMU_RATE_HZ", 30.0)
    assert _claim(table1, "imu-300hz-delay-source")["verdict"] == "holds"


def test_cogging_does_not_double_the_overshoot_but_a_coarser_hub_would(table1):
    c = _claim(table1, "cogging-causes-overshoot")
    ref = table1.references["fig14-clamped-30deg"]
    sc = table1.scenarios["fig14-clamped-30deg"]
    assert c["verdict"] == "contradicted"
    assert c["values"]["0% of full scale"] == pytest.approx(scenario_figures(ref, sc, DEFAULT)["peak_overshoot_deg"])
    coarse = DEFAULT.replace(plant={"cogging_periods": 8.0})  # 4 pole pairs instead of 28
    assert _claim(_run(coarse, ["fig14-clamped-30deg"]), "cogging-causes-overshoot")["verdict"] == "holds"


def test_the_hub_claim_is_never_made_true_by_its_own_scenario():
    """Whatever friction the parameters give the hub, the claim is about the physical hub: not checkable, with
    the torque it would need (mf g rf sin phi, by hand)."""
    p = DEFAULT.plant
    for params in (DEFAULT, DEFAULT.replace(plant={"hub_coulomb_Nm": 50.0, "hub_static_Nm": 60.0})):
        c = _claim(_run(params, ["fig9-unpowered-hold", "fig9-unpowered-topple"]), "coulomb-holds-unpowered")
        assert c["verdict"] == "not checkable" and "by construction" in c["explanation"]
        assert c["values"]["5°"] == pytest.approx(p.mf * p.g * p.rf * math.sin(math.radians(5)))


def test_every_claim_about_a_response_needs_the_papers_five_seconds():
    import dataclasses

    from unicycle_xval.core.scenarios import SCENARIOS

    c = compare([dataclasses.replace(SCENARIOS[n], duration_s=0.5) for n in FIGS], ["paper"], params=DEFAULT)
    for cid in ("fig7-moves-whilst-resting", "fig7-friction-observable", "fig8-control-increases",
                "fig10-little-difference", "clamped-fast-smooth"):
        claim = _claim(c, cid)
        assert claim["verdict"] == "not checkable" and "shorter than the 5 s" in claim["explanation"], cid


def test_a_claim_whose_own_runs_are_refused_is_not_checkable_with_its_quote(table1, monkeypatch):
    """On a unicycle the reference refuses for a claim's own runs (a deliberate refusal here), the claim is not
    checkable, says why, and keeps its quote, section and quantity; every other claim is judged as before."""
    import unicycle_xval.studies.claims.responses as responses

    def refuse(*args, **kwargs):
        raise ValueError("plant: a deliberate refusal")

    monkeypatch.setattr(responses, "run_model", refuse)
    c = _claim(table1, "fig7-friction-observable")
    assert c["verdict"] == "not checkable" and "a deliberate refusal" in c["explanation"]
    assert c["claim"].startswith("The effects of both the linear") and c["where"] == "Sec. 6.1, Fig. 7"
    assert c["quantity"].startswith("change of the late swing")
    assert _claim(table1, "fig7-moves-whilst-resting")["verdict"] == "holds"
