"""The paper's claims (unicycle_xval.studies.claims): each computed from the run on a small comparison, the verdicts'
semantics (a claim is contradicted when the numbers say so, not checkable when its scenarios are missing), and the
numbers against closed forms."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from unicycle_xval.studies.claims.common import CLAIM_KEYS, CLAIM_VERDICTS, lower_gain_margin
from unicycle_xval.studies.claims import CLAIMS, paper_claims, rider_masses, table_rows, to_text
from unicycle_xval.studies.claims.open_questions import rider_mass_claim
from unicycle_xval.analysis import linearise
from unicycle_xval.judge.compare import compare
from unicycle_xval.core.params import DEFAULT
from unicycle_xval.core.scenarios import SCENARIOS
from unicycle_xval.core.simulators import make_plant
from unicycle_xval.core.trajectory import Trajectory

SIMS = ["paper", "mujoco"]
FIGS = ["fig7-open-loop", "fig8-closed-loop", "fig10-open-loop-clamped"]


@pytest.fixture(scope="module")
def comparison():
    """fig7 / fig8 / fig10 (the full 5 s: the rest claim needs it) on paper and mujoco against lagrange: ~2 s."""
    return compare(FIGS, SIMS, params=DEFAULT)


@pytest.fixture(scope="module")
def claims(comparison):
    return {c["id"]: c for c in paper_claims(comparison, recovery=False)}


def _with(comparison, **changes):
    """A copy of the comparison with some fields replaced (the trajectories are shared, not copied)."""
    return dataclasses.replace(comparison, **changes)


def _traj(t, phi, *, theta=None, u=None, scenario="", simulator="lagrange") -> Trajectory:
    n = len(t)
    theta = np.zeros(n) if theta is None else theta
    state = np.column_stack([theta, phi, np.gradient(theta, t), np.gradient(phi, t)])
    return Trajectory(t=t, state=state, x=DEFAULT.plant.rw * theta, u=np.zeros(n) if u is None else u,
                      tau=np.zeros(n), scenario=scenario, simulator=simulator)


# --- the shape of every claim ----------------------------------------------------------------------------------
def test_every_claim_is_there_with_its_fields_and_is_json(claims):
    assert list(claims) == list(CLAIMS) and len(CLAIMS) >= 16
    for cid, c in claims.items():
        assert set(CLAIM_KEYS) <= set(c), cid
        assert c["verdict"] in CLAIM_VERDICTS
        assert c["claim"] and c["where"] and c["quantity"] and c["explanation"], cid
        for v in list(c["values"].values()) + [v for d in c["details"] for v in d["values"].values()]:
            assert v is None or (isinstance(v, float) and math.isfinite(v)), (cid, v)
    json.loads(json.dumps(list(claims.values())))
    head, rows = table_rows(list(claims.values()))
    assert len(rows) == len(claims) and len(head) == len(rows[0]) and "robustness" in head
    assert "fig7-rest-inverted" in to_text(list(claims.values()))


def test_every_judged_verdict_shows_its_threshold_range(claims):
    """A verdict is only as good as its bar: the explanation says what the words are taken to mean, and each
    threshold comes with the range of readings and whether the verdict holds over all of it."""
    for c in claims.values():
        if c["verdict"] == "not checkable":
            continue
        assert c["robustness"], c["id"]
        for r in c["robustness"]:
            lo, hi = r["range"]
            assert lo <= r["threshold"] <= hi and r["statement"].startswith(r["reading"]), c["id"]
            if r["measured"] is not None:
                m, t = r["measured"], r["threshold"]
                assert r["holds"] == (m <= t if r["holds_if"] == "below" else m >= t), c["id"]
                assert r["robust"] == (("every threshold" in r["statement"])), c["id"]


def test_a_reading_says_where_the_verdict_flips():
    from unicycle_xval.studies.claims.common import reading

    r = reading("overshoot", 2.0, 5.0, 1.0, 20.0, holds_if="below", unit="%")
    assert r["holds"] and not r["robust"] and "holds for a threshold >= 2%" in r["statement"]
    assert reading("overshoot", 0.5, 5.0, 1.0, 20.0, holds_if="below")["robust"]
    r = reading("damping", 0.27, 0.5, 0.3, 1.0, holds_if="above")
    assert not r["holds"] and r["robust"] and "contradicted for every threshold" in r["statement"]
    assert reading("damping", 0.4, 0.5, 0.3, 1.0, holds_if="above")["statement"].count("<= 0.4") == 1


def test_the_default_run_verdicts(claims):
    """On fig7 / fig8 / fig10 (paper, mujoco): the claims that need Figs. 13-14 or their own clamped runs are not
    checkable here (tests/test_claims_fair.py judges them)."""
    expected = {"fig7-rest-inverted": "holds", "fig7-moves-whilst-resting": "holds",
                "fig7-friction-observable": "mixed", "fig7-highly-damped": "contradicted",
                "fig8-starts-saturated": "holds", "fig8-control-increases": "holds",
                "fig8-minimal-overshoot": "holds", "fig10-little-difference": "mixed",
                "equations-verified": "contradicted", "theta-relative-to-frame": "inconsistent",
                "clamped-fast-smooth": "not checkable", "motor-saturates-all-cases": "not checkable",
                "saturated-torque-lifts-frame": "not checkable", "ridden-with-these-gains": "not checkable",
                "rider-mass-improves-stability": "mixed", "cogging-causes-overshoot": "not checkable",
                "coulomb-holds-unpowered": "not checkable", "delay-adds-overshoot": "not checkable",
                "imu-300hz-delay-source": "not checkable"}
    assert {k: c["verdict"] for k, c in claims.items()} == expected


# --- Fig. 7 ---------------------------------------------------------------------------------------------------
def test_rest_inverted_reads_the_trajectories(comparison, claims):
    c = claims["fig7-rest-inverted"]
    assert set(c["values"]) == {"lagrange", *SIMS}
    ref = comparison.references["fig7-open-loop"]
    assert c["values"]["lagrange"] == pytest.approx(math.degrees(ref.phi[-1]))
    assert abs(c["values"]["lagrange"] - 180) < 1


def test_rest_inverted_is_contradicted_when_the_frame_ends_elsewhere(comparison):
    ref = comparison.references["fig7-open-loop"]
    moved = dataclasses.replace(ref, state=ref.state + np.array([0.0, math.radians(-10.0), 0.0, 0.0]))
    fake = _with(comparison, references={**comparison.references, "fig7-open-loop": moved})
    (c,) = paper_claims(fake, only=["fig7-rest-inverted"])
    assert c["verdict"] == "contradicted"
    assert c["values"]["lagrange"] == pytest.approx(math.degrees(ref.phi[-1]) - 10)
    assert "`paper`" in c["explanation"] and "`mujoco`" in c["explanation"]  # they would still hold: named


def test_a_shortened_fall_cannot_show_the_rest():
    short = dataclasses.replace(SCENARIOS["fig7-open-loop"], duration_s=1.0)
    c = compare([short], ["paper"], params=DEFAULT)
    (claim,) = paper_claims(c, only=["fig7-rest-inverted"])
    assert claim["verdict"] == "not checkable" and "1 s" in claim["explanation"]


def _closed_form_zeta(p, clamped: bool) -> float:
    """The damping ratio about phi = pi from M(pi), D, K written out (not through the code under test)."""
    j = p.If + p.mf * p.rf**2
    k = p.mf * p.rf * p.g
    if clamped:
        return p.mu_phi / (2 * math.sqrt(k * j))
    m11, a = p.Iw + p.rw**2 * (p.mw + p.mf), -p.mf * p.rw * p.rf  # M12 = mf rw rf cos(pi)
    m = np.array([[m11, a], [a, j]])
    mi = np.linalg.inv(m)
    big = np.block([[np.zeros((2, 2)), np.eye(2)],
                    [-mi @ np.diag([0.0, k]), -mi @ np.diag([p.mu_theta, p.mu_phi])]])
    ev = [e for e in np.linalg.eigvals(big) if e.imag > 1e-9]
    return float(-ev[0].real / abs(ev[0]))


def test_highly_damped_uses_the_linearisation_about_the_hanging_equilibrium(claims):
    c = claims["fig7-highly-damped"]
    p = DEFAULT.plant
    assert c["values"]["lagrange"] == pytest.approx(_closed_form_zeta(p, False), rel=1e-6)
    assert c["values"]["paper"] == pytest.approx(c["values"]["lagrange"], rel=1e-9)  # cos^2(pi) = 1
    clamped = next(d for d in c["details"] if "clamped" in d["quantity"])
    assert clamped["values"]["lagrange"] == pytest.approx(_closed_form_zeta(p, True), rel=1e-6)
    swing = next(d for d in c["details"] if d["quantity"].startswith("first swing past 180° in"))
    assert 30 < swing["values"]["lagrange"] < 60  # the frame swings well past 180 deg
    assert c["verdict"] == "contradicted" and "0.5" in c["explanation"]


def test_heavy_frame_friction_makes_it_highly_damped():
    params = DEFAULT.replace(plant={"mu_phi": 10.0})
    c = compare(["fig7-open-loop"], ["paper"], params=params)
    (claim,) = paper_claims(c, only=["fig7-highly-damped"])
    assert claim["values"]["lagrange"] > 0.5
    assert claim["verdict"] == "holds"


# --- Fig. 8 ---------------------------------------------------------------------------------------------------
def test_fig8_starts_saturated(comparison, claims):
    c = claims["fig8-starts-saturated"]
    assert c["verdict"] == "holds"
    assert c["values"] == {"lagrange": -100.0, "paper": -100.0, "mujoco": -100.0}
    assert c["values"]["lagrange"] == comparison.references["fig8-closed-loop"].u[0]


def test_fig8_minimal_overshoot_holds_on_table_1(claims):
    c = claims["fig8-minimal-overshoot"]
    assert c["verdict"] == "holds"
    assert all(v < 0.01 for v in c["values"].values())
    settle = c["details"][0]["values"]
    assert all(0.3 < v < 1.0 for v in settle.values())


@pytest.fixture(scope="module")
def heavy():
    """A frame the controller cannot hold: mf 85 kg, Kp 1200 V/rad (the saturated 30 N m cannot lift it)."""
    params = DEFAULT.replace(plant={"mf": 85.0}, controller={"Kp": 1200.0, "u_max": 100.0})
    return compare(["fig8-closed-loop"], ["paper"], params=params)


def test_fig8_minimal_overshoot_is_contradicted_when_the_frame_does_not_return(heavy):
    claims = {c["id"]: c for c in paper_claims(heavy, recovery=False)}
    c = claims["fig8-minimal-overshoot"]
    assert c["verdict"] == "contradicted"
    assert "does not return upright" in c["explanation"]
    final = c["details"][1]["values"]["lagrange"]
    assert abs(final) > 90
    assert claims["fig8-starts-saturated"]["verdict"] == "holds"  # it still starts saturated


def test_fig8_starts_saturated_is_contradicted_by_a_gain_too_small_to_saturate():
    params = DEFAULT.replace(controller={"Kp": 100.0})
    c = compare([dataclasses.replace(SCENARIOS["fig8-closed-loop"], duration_s=0.2)], ["paper"], params=params)
    (claim,) = paper_claims(c, only=["fig8-starts-saturated"])
    assert claim["verdict"] == "contradicted"
    assert claim["values"]["lagrange"] == pytest.approx(-100.0 * math.radians(30))


# --- Fig. 10 --------------------------------------------------------------------------------------------------
def test_fig10_difference_is_the_largest_pitch_difference(comparison, claims):
    c = claims["fig10-little-difference"]
    free, clamped = comparison.references["fig7-open-loop"], comparison.references["fig10-open-loop-clamped"]
    assert c["values"]["lagrange"] == pytest.approx(math.degrees(np.max(np.abs(free.phi - clamped.phi))))
    assert set(c["values"]) == {"lagrange", *SIMS}
    assert c["verdict"] == "mixed" and c["values"]["lagrange"] > 15
    # the independent numbers: the RMS and the first-peak difference, computed here
    rms = math.degrees(float(np.sqrt(np.mean((free.phi - clamped.phi) ** 2))))
    peak = math.degrees(abs(float(np.max(free.phi)) - float(np.max(clamped.phi))))
    details = {d["quantity"]: d["values"]["lagrange"] for d in c["details"]}
    assert details["RMS |φ(free) - φ(clamped)| [deg]"] == pytest.approx(rms) and rms < 15 < c["values"]["lagrange"]
    assert details["|highest pitch free - clamped| [deg]"] == pytest.approx(peak) and peak < 15
    assert [r["holds"] for r in c["robustness"]] == [False, True, True, False]  # largest, RMS, peak, ringing


def test_fig10_little_difference_holds_when_the_responses_coincide(comparison):
    free = comparison.references["fig7-open-loop"]
    same = dataclasses.replace(free, state=free.state + np.array([0.0, math.radians(2.0), 0.0, 0.0]))
    fake = _with(comparison, references={**comparison.references, "fig10-open-loop-clamped": same})
    (c,) = paper_claims(fake, only=["fig10-little-difference"])
    assert c["values"]["lagrange"] == pytest.approx(2.0)
    assert c["verdict"] == "holds"


# --- Sec. 7.2: the rider --------------------------------------------------------------------------------------
def test_the_gain_margin_is_the_static_limit():
    """At low gain the upright loop loses stability where the proportional torque no longer beats gravity:
    k Kp (tau_fs / u_max) = mf rf g."""
    for mf in (15.0, 55.0):
        params = DEFAULT.replace(plant={"mf": mf})
        c, p = params.controller, params.plant
        assert lower_gain_margin(params) == pytest.approx(c.Kp * c.torque_per_volt / (p.mf * p.rf * p.g), rel=1e-3)


def test_the_claims_and_the_linearisation_give_the_same_margin_and_recoverable_tilt():
    """One linear analysis: the rider claim's lower gain margin is 1 / ``linearisation.json``'s
    ``gain_margin_low`` and its recoverable tilt is the mf study's, for the same plant (one criterion, one
    resolution, one run length)."""
    params = DEFAULT.replace(plant={"mf": 25.0})
    lin = linearise.linearise(["lagrange"], params, kp_axis=(30.0, 3e5, 2), td_axis=(1e-4, 10.0, 2),
                              mf_values=(25.0,), recovery=True)["stability"]["mf"]
    comparison = compare([dataclasses.replace(SCENARIOS["small-angle-5deg"], duration_s=0.01)], ["lagrange"],
                         params=params)
    (c,) = paper_claims(comparison, only=["rider-mass-improves-stability"], rider_extra_kg=(0.0,))
    margin = c["values"]["mf = 25 kg"]
    assert margin == pytest.approx(1.0 / lin["gain_margin_low"]["lagrange"]["clamped"][0], rel=1e-8)
    tilt = next(d for d in c["details"] if d["quantity"].startswith("largest initial tilt"))["values"]
    assert tilt["mf = 25 kg"] == lin["recovery_deg"]["free-paper"][0]


def test_rider_mass_does_not_improve_stability(comparison):
    (c,) = paper_claims(comparison, only=["rider-mass-improves-stability"], rider_extra_kg=(0.0, 70.0))
    assert c["verdict"] == "contradicted"
    light, heavy = c["values"]["mf = 15 kg"], c["values"]["mf = 85 kg"]
    assert light > 5 and heavy < 1
    angle = next(d for d in c["details"] if d["quantity"].startswith("largest initial tilt"))["values"]
    assert 40 < angle["mf = 15 kg"] < 45  # docs/analyses.md's "up to about 43 deg"
    assert angle["mf = 85 kg"] < angle["mf = 15 kg"]


def test_the_rider_masses_are_relative_to_the_frame():
    """Table 1's 20, 40 and 70 kg riders on its 15 kg frame, exactly; on a 2.5 kg frame the same multiples."""
    assert rider_masses(15.0) == (15.0, 35.0, 55.0, 85.0)
    assert rider_masses(2.5) == pytest.approx((2.5, 2.5 * 7 / 3, 2.5 * 11 / 3, 2.5 * 17 / 3))


#: the small unicycle a user tried (issue 25): a 70 kg rider on its 2.5 kg frame is a plant the reference refuses
SMALL = DEFAULT.replace(plant={"rw": 0.08, "rf": 0.12, "mw": 0.8, "mf": 2.5, "If": 0.012, "Iw": 0.0026,
                               "mu_phi": 0.2, "mu_theta": 0.01}, controller={"Kp": 100.0, "tau_full_scale": 5.0})


def test_a_rider_mass_the_reference_cannot_resolve_is_not_checkable_not_unrecovered():
    with pytest.raises(ValueError, match="sub-steps"):
        make_plant("lagrange", SMALL.replace(plant={"mf": 72.5}))
    c = rider_mass_claim(SMALL, extras=(0.0, 70.0))
    tilt = next(d for d in c["details"] if d["quantity"].startswith("largest initial tilt"))["values"]
    assert tilt["mf = 72.5 kg"] is None and tilt["mf = 2.5 kg"] > 45  # the small frame itself recovers
    assert "Not checkable at `mf = 72.5 kg`" not in c["explanation"]  # the key is named as it is, without quotes
    assert "Not checkable at mf = 72.5 kg (plant: its fastest time scale" in c["explanation"]
    assert c["values"]["mf = 72.5 kg"] > 0  # the linear margin needs no run: it is still there


# --- the equations --------------------------------------------------------------------------------------------
def test_equations_verified_is_contradicted_by_the_engines(claims):
    c = claims["equations-verified"]
    assert c["verdict"] == "contradicted"
    assert c["values"]["paper"] > 45 and c["values"]["mujoco"] < 1e-5
    assert "`fig7-open-loop`" in c["explanation"]


def test_equations_verified_holds_when_the_published_model_agrees(comparison):
    """Even from 5 deg the suite's bars flag `paper` (0.006 deg against bars of 1e-9 deg): the claim is judged by the
    verdicts, so a published model the suite found in agreement would make it hold."""
    small = compare([dataclasses.replace(SCENARIOS["small-angle-5deg"], duration_s=1.0)], ["paper", "mujoco"],
                    params=DEFAULT)
    (claim,) = paper_claims(small, only=["equations-verified"])
    assert claim["verdict"] == "contradicted" and "`small-angle-5deg`" in claim["explanation"]
    agreeing = [dataclasses.replace(r, verdict="agree") if r.simulator == "paper" else r for r in comparison.results]
    (claim,) = paper_claims(_with(comparison, results=agreeing), only=["equations-verified"])
    assert claim["verdict"] == "holds"


def test_equations_verified_needs_both_sides():
    no_paper = compare([dataclasses.replace(SCENARIOS["small-angle-5deg"], duration_s=0.2)], ["mujoco"],
                       params=DEFAULT)
    (claim,) = paper_claims(no_paper, only=["equations-verified"])
    assert claim["verdict"] == "not checkable" and "`paper`" in claim["explanation"]


def test_theta_relative_contradicts_the_published_mass_matrix(claims):
    c = claims["theta-relative-to-frame"]
    p = DEFAULT.plant
    assert c["verdict"] == "inconsistent"  # the paper's text against its own equations
    assert c["values"]["θ absolute"] < 1e-12
    m12 = c["details"][0]["values"]
    assert m12["θ relative to the frame"] == pytest.approx(p.Iw + p.rw**2 * (p.mw + p.mf), rel=1e-9)


def test_the_relative_angle_mass_matrix_by_sympy():
    """The numbers above, derived symbolically: with theta relative, M12 = M11 + mf rw rf cos(phi)."""
    from unicycle_xval.integrations.pytest_plugin import require

    sp = require("sympy", "sympy derives the kinetic energy")
    iw, mw, mf, rw, rf, i_f, phi, td, pd = sp.symbols("Iw mw mf rw rf If phi td pd")
    wheel = td + pd  # the wheel's absolute rate when theta is relative to the frame
    k = (iw * wheel**2 / 2 + mw * (rw * wheel) ** 2 / 2 + mf / 2 * (rw * wheel + rf * sp.cos(phi) * pd) ** 2
         + i_f * pd**2 / 2)
    m12 = sp.diff(k, td, pd)
    assert sp.simplify(m12 - (iw + rw**2 * (mf + mw) + mf * rw * rf * sp.cos(phi))) == 0


# --- scenarios that are missing, or not yet in the suite ------------------------------------------------------
def test_missing_scenarios_are_not_checkable(claims):
    for cid in ("delay-adds-overshoot", "imu-300hz-delay-source", "cogging-causes-overshoot",
                "clamped-fast-smooth"):
        c = claims[cid]
        assert c["verdict"] == "not checkable" and "fig1" in c["explanation"] and c["values"] == {}, cid


def test_a_comparison_without_the_figures_leaves_their_claims_not_checkable():
    c = compare([dataclasses.replace(SCENARIOS["fig13-clamped-15deg"], duration_s=0.2)], ["paper"], params=DEFAULT)
    claims = {x["id"]: x for x in paper_claims(c, recovery=False)}
    for cid, scenario in (("fig7-rest-inverted", "fig7-open-loop"), ("fig8-starts-saturated", "fig8-closed-loop"),
                          ("fig8-minimal-overshoot", "fig8-closed-loop"),
                          ("fig10-little-difference", "fig7-open-loop")):
        assert claims[cid]["verdict"] == "not checkable" and scenario in claims[cid]["explanation"], cid
    assert claims["fig7-highly-damped"]["verdict"] == "contradicted"  # the linearisation alone answers
    assert claims["theta-relative-to-frame"]["verdict"] == "inconsistent"  # needs no run at all


def test_unknown_claim_id_is_refused(comparison):
    with pytest.raises(KeyError, match="unknown claim"):
        paper_claims(comparison, only=["no-such-claim"])


def test_the_claims_are_a_report_section_near_the_top(claims, tmp_path):
    from unicycle_xval.studies.claims import ClaimsSection
    from unicycle_xval.report.document import Table, to_html

    listed = list(claims.values())
    section = ClaimsSection(listed)
    assert section.key == "paper_claims" and section.placement == "top"
    assert section.to_json() == listed  # summary.json: the list itself
    json.dumps(section.to_json())
    blocks = section.blocks(tmp_path)
    (table,) = [b for b in blocks if isinstance(b, Table)]
    assert [row[0] for row in table.rows] == list(claims)
    assert {row[2] for row in table.rows} <= set(CLAIM_VERDICTS)
    assert all(len(c) == len(table.head) for c in table.colours)
    colours = {row[2]: table.colours[i][2] for i, row in enumerate(table.rows)}
    assert len(set(colours.values())) == len(colours)  # one colour per verdict
    assert ">The paper's claims, checked</h2>" in to_html(blocks, title="t")


def test_a_run_without_the_scenarios_says_not_checkable(tmp_path):
    """The section works on any run: the claims whose scenarios are missing say why, the table still renders."""
    from unicycle_xval.studies.claims import ClaimsSection, paper_claims

    small = compare(["small-angle-5deg"], ["paper"], params=DEFAULT)
    out = paper_claims(small, recovery=False)
    section = ClaimsSection(out)
    verdicts = {c["id"]: c["verdict"] for c in section.to_json()}
    assert verdicts["fig7-rest-inverted"] == "not checkable" and verdicts["coulomb-holds-unpowered"] == "not checkable"
    assert section.blocks(tmp_path)


def test_a_run_of_selected_scenarios_says_why_the_rider_claim_is_not_checked(tmp_path, capsys):
    """The rider claim needs runs of its own (about 7 s): a run without fig8-closed-loop at full length leaves them
    out and says so, while every other claim is still judged from the run."""
    from unicycle_xval.cli.compare import main

    out = tmp_path / "rep"
    assert main(["--simulator", "paper", "--scenario", "fig8-closed-loop", "--duration", "1", "--no-video",
                 "--quiet", "--jobs", "1", "--out", str(out)]) == 0
    claims = {c["id"]: c for c in json.loads((out / "summary.json").read_text())["paper_claims"]}
    rider = claims["rider-mass-improves-stability"]
    assert rider["verdict"] == "not checkable" and "fig8-closed-loop at full length" in rider["explanation"]
    assert claims["fig8-starts-saturated"]["verdict"] == "holds"
    capsys.readouterr()


def test_a_shortened_run_leaves_the_claims_own_runs_out_and_says_so(monkeypatch):
    """The delay, IMU and cogging claims each make runs of Fig. 14's clamped loop of their own (30 in all, 5 s
    each): only when the run includes fig14-clamped-30deg at full length, as the rider claim's; at full length they
    are made (and checked elsewhere)."""
    from unicycle_xval.studies.claims import open_questions

    short = compare([dataclasses.replace(SCENARIOS["fig14-clamped-30deg"], duration_s=0.2)], ["paper"],
                    params=DEFAULT)
    own = ("delay-adds-overshoot", "imu-300hz-delay-source", "cogging-causes-overshoot")

    def refused(*args, **kwargs):
        raise AssertionError("a claim made its own run in a shortened comparison")
    monkeypatch.setattr(open_questions, "run_model", refused)
    monkeypatch.setattr(open_questions, "_clamped_overshoot", open_questions._clamped_overshoot.__wrapped__)  # uncached
    for c in paper_claims(short, only=own):
        assert c["verdict"] == "not checkable" and "at full length (5 s; here 0.2 s)" in c["explanation"], c["id"]
    full = dataclasses.replace(short, scenarios={"fig14-clamped-30deg": SCENARIOS["fig14-clamped-30deg"]})
    with pytest.raises(AssertionError, match="its own run"):
        paper_claims(full, only=own[:1])
