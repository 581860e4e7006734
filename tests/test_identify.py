"""Identification from a log: proven on synthetic logs whose truth only this file knows.

The hidden truth of every synthetic log here is TRUTH: a frame inertia of 0.5 kg m^2 and a frame friction of
3.0 N m s/rad, where the fits start from Table 1's 0.45 and 3.5 (11 % and 14 % off). The logs' sensors: an IMU
with 1e-3 rad of white noise and a 1e-4 rad quantum, a 4096-count encoder with 1e-3 rad of noise.
"""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from unicycle_xval.cli import main as cli
from unicycle_xval.core.params import DEFAULT
from unicycle_xval.core.scenarios import SCENARIOS
from unicycle_xval.studies.identify.compare import check_identifiable, identify, verdicts
from unicycle_xval.studies.identify.fit import fit_scipy, unexplained_above
from unicycle_xval.studies.identify.log import Log, LogError, read_log
from unicycle_xval.studies.identify.problem import FitError, Problem, problem_for, segments, unknowns
from unicycle_xval.studies.identify.synthetic import Sensors, synthetic_log, write_log
from unicycle_xval.studies.identify.sysid import available as sysid_available, fit_sysid

TRUTH = {"If": 0.5, "mu_phi": 3.0}
NAMES = ["If", "mu_phi"]


def _scenario(duration: float, name: str = "fig8-closed-loop-motor"):
    return dataclasses.replace(SCENARIOS[name], duration_s=duration)


def _log(duration=0.3, seed=1, simulator="lagrange", truth=None, **kw) -> Log:
    params = DEFAULT.replace(plant=truth or TRUTH)
    return synthetic_log(simulator, params, _scenario(duration), Sensors(seed=seed), **kw)


def _near(estimate, truth: float, k: float = 1.5) -> bool:
    """A single log's estimate within k of its intervals of the truth: a 95 % interval misses one log in twenty by
    design, so one seed is held to 1.5 of them (a 0.3 % chance of a miss); the level itself is the coverage test's."""
    return abs(estimate.value - truth) <= k * estimate.engine_half_width


def _fit(log: Log, simulator="lagrange", names=NAMES, params=DEFAULT, clamped=False):
    with problem_for(simulator, params, log, names, actuation="paper" if clamped else "motor",
                     clamped=clamped) as problem:
        return fit_scipy(problem)


# --- the statistics: intervals that mean what they say ---------------------------------------------------------
def test_the_intervals_cover_the_truth_at_their_level_over_seeds():
    """20 logs that differ only in their noise: about 95 % of the 95 % intervals contain the truth (at least 34
    of 40: P < 1 % by chance), the errors in units of their own standard error spread as N(0, 1) does (a factor
    of 2 wrong in the intervals moves that spread outside [0.7, 1.4]), and no correct model's residual is called
    unexplained."""
    hits, scores, worst = 0, [], 0.0
    for seed in range(20):
        fit = _fit(_log(seed=seed))
        for e in fit.estimates:
            hits += e.covers(TRUTH[e.name])
            scores.append((e.value - TRUTH[e.name]) / (e.half_width / 1.96))
        worst = max(worst, max(fit.normalised_rms.values()))
    assert hits >= 34, f"{hits} of 40 intervals contain the truth"
    assert 0.7 < float(np.std(scores)) < 1.4, scores
    assert worst < unexplained_above(301), worst


def test_the_intervals_shrink_as_the_log_grows():
    """Under a persistent excitation (a binary torque added to the balancing loop, as an identification
    experiment injects), four times the log gives about half the interval (1/sqrt(T))."""
    widths = {}
    for duration in (1.0, 4.0):
        params = DEFAULT.replace(plant=TRUTH)
        log = synthetic_log("lagrange", params, dataclasses.replace(_scenario(duration, "small-angle-5deg"),
                                                                     actuation="motor"), Sensors(seed=3),
                            excite_Nm=3.0)
        fit = _fit(log)
        assert all(_near(e, TRUTH[e.name]) for e in fit.estimates)
        widths[duration] = {e.name: e.half_width for e in fit.estimates}
    for name in NAMES:
        assert 0.35 < widths[4.0][name] / widths[1.0][name] < 0.7, widths


# --- every engine, one truth ------------------------------------------------------------------------------------
@pytest.mark.parametrize("simulator", ["mujoco", "pymunk", "pybullet", "drake"])
def test_every_engine_recovers_the_truth_and_its_step_explains_its_offset(simulator):
    """A log of the exact model: each engine's interval (noise and its own measured step bias) contains the
    truth, and its estimate less that bias is lagrange's to a tenth of the interval: what the engines differ by
    is their step, measured (Drake's first-order step moves If by ~0.6 % at the suite's step, more than the noise
    allows, and the correction puts it back)."""
    log = _log(seed=11)
    ref = _fit(log)
    fit = _fit(log, simulator)
    for e in fit.estimates:
        assert _near(e, TRUTH[e.name]), (e.name, e.value, e.half_width, e.step_bias)
        assert abs(e.value - e.step_bias - ref.estimate(e.name).value) < 0.1 * e.half_width
    assert fit.explained


@pytest.mark.parametrize("generator", ["mujoco", "pymunk"])
def test_a_log_from_another_engine_is_recovered_by_the_reference(generator):
    """A log made by another engine (its step in it): lagrange's estimate is off the truth by no more than its
    interval and the generator's own step bias (measured by the generator's fit of the same log)."""
    log = _log(seed=21, simulator=generator)
    own = _fit(log, generator)
    ref = _fit(log)
    for e in ref.estimates:
        assert abs(e.value - TRUTH[e.name]) <= e.half_width + abs(own.estimate(e.name).step_bias)
        assert _near(own.estimate(e.name), TRUTH[e.name])


def test_mujocos_two_routes_give_the_same_estimates_and_intervals():
    """scipy's trust region with the suite's Jacobian and mujoco.sysid's optimiser (mujoco.minimize, its own
    finite differences) on one residual: the same optimum to far below the interval, the same intervals
    (mujoco.sysid.calculate_intervals against the suite's)."""
    from conftest import require_that

    require_that(sysid_available() is None, what="mujoco.sysid (mujoco[sysid] >= 4.2)")
    log = _log(seed=4, simulator="mujoco")
    with problem_for("mujoco", DEFAULT, log, NAMES, actuation="motor", clamped=False) as problem:
        a = fit_scipy(problem)
        b = fit_sysid(problem)
    assert b.route == "mujoco.sysid"
    for name in NAMES:
        ea, eb = a.estimate(name), b.estimate(name)
        assert abs(ea.value - eb.value) < 1e-3 * ea.half_width
        assert b.extra["sysid_half_width"][name] == pytest.approx(ea.half_width, rel=0.02)
        assert _near(ea, TRUTH[name])


# --- what a fit detects ---------------------------------------------------------------------------------------
def test_the_published_model_mis_identifies_the_frame_and_is_named():
    """The paper's mass matrix drops part of the frame's kinetic energy: fitted to a log of the consistent
    model, it puts If ~15 % high, outside its interval, and leaves a residual the noise cannot explain; the
    cross-engine verdict names it, for its model."""
    log = _log(duration=1.0, seed=2)
    ident = identify(log, DEFAULT, ["lagrange", "paper"], NAMES, actuation="motor", clamped=False, sysid=False)
    paper, ref = ident.fits["paper"], ident.fits["lagrange"]
    e = paper.estimate("If")
    assert e.value > TRUTH["If"] * 1.08 and not e.covers(TRUTH["If"])
    assert not paper.explained and ref.explained
    verdict = {v.name: v for v in ident.verdicts}["If"]
    assert not verdict.agree and [s for s, _ in verdict.outliers] == ["paper"]
    assert verdict.outliers[0][1].startswith("model")


def test_a_parameter_left_out_of_the_fit_leaves_a_residual_that_says_so():
    """A log of a 10 % heavier frame fitted for If and mu_phi only: the residual is not explained."""
    fit = _fit(_log(duration=1.0, seed=5, truth={**TRUTH, "mf": 16.5}))
    assert not fit.explained, fit.normalised_rms


def test_the_verdict_names_the_engine_whose_interval_leaves_the_others():
    """Intervals on a line share a point exactly when every pair overlaps; one engine moved away is named."""
    log = _log(seed=8)
    fit = _fit(log)
    moved = dataclasses.replace(fit, simulator="pymunk", estimates=[dataclasses.replace(
        e, value=e.value + 5 * e.half_width) for e in fit.estimates])
    names = {v.name: v for v in verdicts({"lagrange": fit, "mujoco": fit, "pymunk": moved}, NAMES)}
    assert all(not v.agree and [s for s, _ in v.outliers] == ["pymunk"] for v in names.values())
    assert all(v.agree for v in verdicts({"lagrange": fit, "mujoco": fit}, NAMES))


# --- the kinds of log ------------------------------------------------------------------------------------------
def test_a_log_at_another_rate_and_start_time_is_replayed_exactly():
    """A 250 Hz controller logged at 250 Hz, its clock starting at 12.3 s, replayed by the suite's 1 kHz loop:
    the torque held between samples is the one applied, so the truth is recovered."""
    truth = DEFAULT.replace(plant=TRUTH, controller={"rate_hz": 250.0})
    log = synthetic_log("lagrange", truth, _scenario(0.6), Sensors(seed=6))
    log = dataclasses.replace(log, t=log.t + 12.3)
    fit = _fit(log)
    assert fit.samples == 151
    assert all(_near(e, TRUTH[e.name]) for e in fit.estimates)
    assert fit.explained


def test_a_log_without_input_is_replayed_closed_loop():
    log = _log(duration=1.0, seed=7, input_name="none")
    assert log.input is None
    fit = _fit(log)
    assert all(_near(e, TRUTH[e.name]) for e in fit.estimates) and fit.explained


def test_the_imus_delay_is_identified():
    truth = DEFAULT.replace(plant=TRUTH, sensor={"delay_s": 0.005})
    log = synthetic_log("lagrange", truth, _scenario(0.5), Sensors(seed=9))
    fit = _fit(log, names=["If", "mu_phi", "delay_s"])
    d = fit.estimate("delay_s")
    assert _near(d, 0.005) and d.half_width < 0.001
    assert _near(fit.estimate("If"), TRUTH["If"])


def test_a_clamped_log_cannot_identify_the_wheel():
    truth = DEFAULT.replace(plant=TRUTH)
    log = synthetic_log("lagrange", truth, _scenario(0.5, "fig14-clamped-30deg"), Sensors(seed=1))
    why = check_identifiable(log, DEFAULT, "lagrange", ["If", "mw"], actuation="paper", clamped=True)
    assert why is not None and "mw" in why and "clamped" in why and "If" not in why.split("identify")[1]
    assert check_identifiable(log, DEFAULT, "lagrange", ["If"], actuation="paper", clamped=True) is None


def test_a_log_at_rest_with_a_constant_input_excites_nothing():
    t = np.arange(200) * 1e-3
    log = Log("rest.csv", t, {"phi": np.zeros(200), "theta": np.zeros(200)}, "tau", np.zeros(200))
    why = check_identifiable(log, DEFAULT, "lagrange", NAMES, actuation="motor", clamped=False)
    assert why is not None and "If" in why and "mu_phi" in why and "constant" in why


# --- bad input: one line, exit 2, nothing written ---------------------------------------------------------------
GOOD_HEAD = "t [s],phi [rad],tau [N m]\n"
GOOD_ROWS = "".join(f"{k * 1e-3!r},{0.1 - 1e-4 * k!r},0.0\n" for k in range(40))


@pytest.mark.parametrize("text, message", [
    ("t,theta,tau\n" + "0,0,0\n" * 30, "no column 'phi'"),
    ("phi,tau\n" + "0,0\n" * 30, "no column 't'"),
    (GOOD_HEAD + GOOD_ROWS + "0.01,0.1,0\n", "the time goes back"),
    (GOOD_HEAD + GOOD_ROWS + f"{39e-3!r},0.1,0\n", "the time repeats"),
    (GOOD_HEAD + GOOD_ROWS.replace("0.1,", "nan,", 1), "not a finite number"),
    (GOOD_HEAD + GOOD_ROWS.replace("0.1,", "abc,", 1), "is not a number"),
    (GOOD_HEAD + "0,0.1,0\n" * 3, "a fit needs at least"),
    ("t [s],phi [deg],tau\n" + GOOD_ROWS, "in [deg], expected [rad]"),
    (GOOD_HEAD + GOOD_ROWS + "0.5,0.1\n", "has 2 fields"),
    ("just some words in a file\nand another line\n", "not a CSV file with a header"),
    ("", "empty"),
])
def test_a_bad_log_is_refused_in_one_line(tmp_path, capsys, text, message):
    path = tmp_path / "log.csv"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(LogError, match=message.replace("[", r"\[").replace("]", r"\]").replace("(", r"\(")):
        read_log(path)
    out = tmp_path / "out"
    assert cli(["identify", "--log", str(path), "--fit", "If", "--simulator", "lagrange", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message.split("[")[0].strip() in err
    assert not out.exists()


def test_a_binary_file_is_not_a_log(tmp_path):
    path = tmp_path / "log.csv"
    path.write_bytes(b"\x89PNG\r\n\x1a\n\0\0\0")
    with pytest.raises(LogError, match="not a CSV file"):
        read_log(path)


@pytest.mark.parametrize("argv, message", [
    (["--fit", "k_tau"], "not a parameter a log can identify"),
    (["--fit", "If,If"], "given twice"),
    (["--fit", "If", "--bounds", "If=0.6:1"], "not within"),
    (["--fit", "If", "--bounds", "mf=1:2"], "not among the fitted"),
    (["--fit", "If", "--noise", "x=1e-3"], "not an output of this log"),
    (["--fit", "If", "--segment", "0"], "--segment"),
    (["--fit", "If,mw", "--clamped", "--actuation", "paper"], "clamped"),
])
def test_bad_options_are_refused_in_one_line(tmp_path, capsys, argv, message):
    path = tmp_path / "log.csv"
    write_log(_log(duration=0.1), path)
    out = tmp_path / "out"
    assert cli(["identify", "--log", str(path), "--simulator", "lagrange", "--out", str(out), *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message in err, err
    assert not out.exists()


def test_the_log_round_trips_through_its_csv(tmp_path):
    log = _log(duration=0.1)
    write_log(log, tmp_path / "log.csv")
    back = read_log(tmp_path / "log.csv")
    assert np.array_equal(back.t, log.t) and np.array_equal(back.input, log.input)
    assert all(np.array_equal(back.outputs[c], log.outputs[c]) for c in log.outputs)
    assert back.input_name == "tau"


def test_a_trajectory_csv_is_a_log(tmp_path):
    """What compare writes (t, theta, phi, the rates, x, u, tau) reads as a log: the outputs theta, phi and x,
    the input tau (what was applied; u, its command, is then not used), the rates ignored (no rig measures them
    as such)."""
    from unicycle_xval.core.loop import simulate
    from unicycle_xval.core.simulators import make_plant

    with make_plant("lagrange", DEFAULT) as plant:
        traj = simulate(plant, _scenario(0.05), DEFAULT)
    traj.write_csv(tmp_path / "traj.csv")
    log = read_log(tmp_path / "traj.csv")
    assert set(log.outputs) == {"phi", "theta", "x"} and log.input_name == "tau"
    assert np.array_equal(log.input, traj.tau) and set(log.ignored) == {"theta_dot", "phi_dot", "u"}


# --- the command -------------------------------------------------------------------------------------------------
def test_the_command_writes_the_cross_engine_report(tmp_path, capsys):
    path = tmp_path / "log.csv"
    write_log(_log(duration=0.3, seed=3, simulator="mujoco"), path)
    out = tmp_path / "out"
    code = cli(["identify", "--log", str(path), "--fit", "If,mu_phi", "--simulator", "lagrange",
                "--simulator", "mujoco", "--out", str(out), "--quiet"])
    assert code == 0
    stdout = capsys.readouterr().out
    assert "If" in stdout and "mu_phi" in stdout
    data = json.loads((out / "identify.json").read_text())
    assert set(data["fits"]) == {"lagrange", "mujoco"} and data["failed"] == {}
    assert set(data["verdicts"]) == {"If", "mu_phi"}
    for fit in data["fits"].values():
        for name, e in fit["estimates"].items():
            lo, hi = e["interval"]
            assert lo < e["value"] < hi and abs(e["value"] - TRUTH[name]) <= 1.5 * e["engine_half_width"]
        assert fit["condition_number"] > 1 and math.isfinite(fit["condition_number"])
    if sysid_available() is None:
        assert data["mujoco_sysid"]["route"] == "mujoco.sysid"
    md = (out / "identify.md").read_text()
    assert "| simulator | If [kg m^2] | mu_phi [N m s/rad]" in md and "Do the engines agree?" in md
    assert (out / "identify.html").read_text().startswith("<!DOCTYPE html>")
    assert (out / "identify.png").stat().st_size > 1000


def test_the_bounds_must_contain_the_start():
    log = _log(duration=0.1)
    with pytest.raises(FitError, match="not within"):
        unknowns(DEFAULT, ["Iw"], log, clamped=False, bounds={"Iw": (0.2, 0.3)})


def test_the_hubs_dry_friction_and_cogging_are_identified():
    """On the clamped rig (Fig. 14) with the hub's Coulomb friction 1.0 N m and cogging 0.5 N m hidden, fitted from
    0.5 and 0.3: both recovered within their intervals, through the plant's stick-slip stepping."""
    hidden = {**TRUTH, "hub_coulomb_Nm": 1.0, "cogging_Nm": 0.5}
    log = synthetic_log("lagrange", DEFAULT.replace(plant=hidden), _scenario(1.0, "fig14-clamped-30deg"),
                        Sensors(seed=2))
    start = DEFAULT.replace(plant={**TRUTH, "hub_coulomb_Nm": 0.5, "cogging_Nm": 0.3})
    fit = _fit(log, names=["hub_coulomb_Nm", "cogging_Nm"], params=start, clamped=True)
    for e in fit.estimates:
        assert _near(e, hidden[e.name]) and e.half_width < 0.5 * hidden[e.name], e


def test_the_fits_do_not_depend_on_the_number_of_workers(tmp_path):
    path = tmp_path / "log.csv"
    write_log(_log(duration=0.2, seed=12), path)
    out = {}
    for jobs in (1, 2):
        assert cli(["identify", "--log", str(path), "--fit", "If,mu_phi", "--simulator", "lagrange", "--simulator",
                    "pymunk", "--jobs", str(jobs), "--no-sysid", "--no-plots", "--quiet",
                    "--out", str(tmp_path / str(jobs))]) == 0
        data = json.loads((tmp_path / str(jobs) / "identify.json").read_text())
        for fit in data["fits"].values():
            fit.pop("seconds")
        out[jobs] = (data["fits"], data["verdicts"])
    assert out[1] == out[2]


def test_a_clamped_log_confounds_the_frames_mass_and_reach_and_says_so():
    """On the clamped rig the frame shows only mf rf (its weight's moment) and If + mf rf^2 (its inertia about
    the axle): with If held, mf and rf move together; the fit says they are confounded, and the report tells
    the user what to do."""
    from unicycle_xval.studies.identify.compare import Identification
    from unicycle_xval.studies.identify.output import blocks
    from unicycle_xval.report.document import to_markdown

    truth = DEFAULT.replace(plant={"mu_phi": 3.0})
    log = synthetic_log("lagrange", truth, _scenario(0.5, "fig14-clamped-30deg"), Sensors(seed=3))
    fit = _fit(log, names=["mf", "rf"], params=truth, clamped=True)
    (a, b, c), = fit.confounded()
    assert {a, b} == {"mf", "rf"} and c < -0.99
    assert fit.estimate("mf").value * fit.estimate("rf").value == pytest.approx(15.0 * 0.3, rel=2e-3)
    ident = Identification(log, truth, ["mf", "rf"], {"lagrange": fit}, {}, None, verdicts({"lagrange": fit},
                                                                                            ["mf", "rf"]))
    md = to_markdown(blocks(ident, command=None, figure=None), root=None)
    assert "mf and rf are confounded" in md


@pytest.mark.parametrize("unicycle", ["examples/regressions/small-unicycle.toml", "examples/heavy.toml"])
def test_another_unicycle_is_identified_as_well(unicycle):
    """Nothing in the fit is tuned to Table 1 (the stretches follow the unicycle's own unstable pole, the noise
    comes from the log): on a small unicycle (a 2.5 kg frame, a 25 ms e-folding time) and a heavy one, a MuJoCo
    log of a frame 10 % harder to turn and 10 % more damped is recovered within the intervals, and the published
    model is still named."""
    from pathlib import Path

    from unicycle_xval.core.params import load_params

    base = load_params(Path(__file__).resolve().parents[1] / unicycle)
    hidden = {"If": base.plant.If * 1.1, "mu_phi": base.plant.mu_phi * 1.1}
    log = synthetic_log("mujoco", base.replace(plant=hidden), _scenario(0.6), Sensors(seed=4))
    ident = identify(log, base, ["lagrange", "paper"], NAMES, actuation="motor", clamped=False, sysid=False)
    assert all(_near(e, hidden[e.name]) for e in ident.fits["lagrange"].estimates)
    assert ident.fits["lagrange"].explained
    assert {s for v in ident.verdicts for s, _ in v.outliers} == {"paper"}


def test_a_log_that_samples_the_input_too_coarsely_is_warned_of_and_not_explained(tmp_path, capsys):
    """A 1 kHz loop logged at 100 Hz: the torque it changed between samples is not in the log, so no parameters
    reproduce it; the command says so twice (the coarse input, the residual), and does not pretend."""
    log = _log(duration=0.5, seed=1)
    coarse = Log("coarse.csv", log.t[::10], {c: v[::10] for c, v in log.outputs.items()}, "tau", log.input[::10])
    write_log(coarse, tmp_path / "coarse.csv")
    assert cli(["identify", "--log", str(tmp_path / "coarse.csv"), "--fit", "If,mu_phi", "--simulator", "lagrange",
                "--no-plots", "--out", str(tmp_path / "out")]) == 0
    captured = capsys.readouterr()
    assert "samples its input every 10 ms, the controller acts every 1 ms" in captured.err
    assert "lagrange: its best fit does not explain the log" in captured.out
    assert "Note: the log samples its input every 10 ms" in (tmp_path / "out" / "identify.md").read_text()


def test_a_parameter_named_with_its_section_is_the_same_parameter():
    log = _log(duration=0.2, seed=13)
    ident = identify(log, DEFAULT, ["lagrange"], ["plant.If", "mu_phi"], actuation="motor", clamped=False,
                     sysid=False)
    assert ident.names == NAMES and [v.name for v in ident.verdicts] == NAMES
    assert ident.fits["lagrange"].estimate("If").value == _fit(log).estimate("If").value


def test_a_log_of_what_the_controller_read_is_fitted_through_the_imu_model():
    """A rig logs what its controller read: a 300 Hz IMU's samples, each 5 ms late and held over three ticks
    (noise and quantum per sample). With the IMU's rate in the parameters each sample is compared once at its own
    time and the truth comes back; read as a sample every tick, the holds bias mu_phi by ~6 % and the residual
    says the model does not explain the log."""
    imu = {"rate_hz": 300.0, "delay_s": 0.005, "noise_phi_rad": 1e-3, "quantization_rad": 1e-4, "seed": 4}
    truth = DEFAULT.replace(plant=TRUTH, sensor=imu)
    log = synthetic_log("lagrange", truth, _scenario(1.0), Sensors(seed=4), imu=True)
    held = _fit(log, params=DEFAULT.replace(sensor={"rate_hz": 300.0, "delay_s": 0.005}))
    assert len(held.measured["phi"]) == 299 and held.explained
    assert all(_near(e, TRUTH[e.name]) for e in held.estimates)
    naive = _fit(log, params=DEFAULT.replace(sensor={"delay_s": 0.005}))
    assert not naive.explained and not naive.estimate("mu_phi").covers(TRUTH["mu_phi"])
    with pytest.raises(FitError, match="delay moves which sample is read"):
        _fit(log, names=["If", "delay_s"], params=DEFAULT.replace(sensor={"rate_hz": 300.0}))


def test_a_log_of_the_controllers_input_gives_the_torque_it_applied(tmp_path, capsys):
    """A log without its input but with the pitch the controller read (a 300 Hz IMU held over the ticks): the
    controller of the parameters run on it gives back the torque applied, bit for bit, and the log is then fitted
    open loop through the IMU model, the truth recovered."""
    from unicycle_xval.core.loop import simulate
    from unicycle_xval.core.simulators import make_plant
    from unicycle_xval.studies.identify.log import with_controller_input

    imu = {"rate_hz": 300.0, "delay_s": 0.005, "noise_phi_rad": 1e-3, "quantization_rad": 1e-4, "seed": 6}
    truth = DEFAULT.replace(plant=TRUTH, sensor=imu)
    log = synthetic_log("lagrange", truth, _scenario(1.0), Sensors(seed=6), imu=True, input_name="none")
    with make_plant("lagrange", truth) as plant:
        applied = simulate(plant, _scenario(1.0), truth).tau
    assert np.array_equal(with_controller_input(log, DEFAULT).input, applied)
    write_log(log, tmp_path / "log.csv")
    (tmp_path / "imu.toml").write_text("[sensor]\nrate_hz = 300.0\ndelay_s = 0.005\n", encoding="utf-8")
    out = tmp_path / "out"
    assert cli(["identify", "--log", str(tmp_path / "log.csv"), "--params", str(tmp_path / "imu.toml"),
                "--input-from-controller", "--fit", "If,mu_phi", "--simulator", "lagrange", "--no-plots", "--quiet",
                "--out", str(out)]) == 0
    fit = json.loads((out / "identify.json").read_text())["fits"]["lagrange"]
    assert fit["explained"]
    for name, e in fit["estimates"].items():
        assert abs(e["value"] - TRUTH[name]) <= 1.5 * e["engine_half_width"]
    with pytest.raises(LogError, match="one sample per control tick"):
        with_controller_input(Log("x.csv", log.t[::2], {"phi": log.outputs["phi"][::2]}), DEFAULT)


def test_a_pitch_read_before_a_stretch_began_is_predicted_by_the_stretch_before():
    """With a 20 ms IMU delay the first samples of a stretch were taken before it began: they come from the
    previous stretch's run, not a cubic extrapolation (6.7e-4 rad off before the fix). A noiseless log predicted
    at the true values and starts is reproduced to round-off at the boundary as elsewhere."""
    from unicycle_xval.core.loop import simulate
    from unicycle_xval.core.simulators import make_plant

    truth = DEFAULT.replace(plant=TRUTH, sensor={"delay_s": 0.02})
    quiet = Sensors(noise={"phi": 0.0, "theta": 0.0}, quantum={"phi": 0.0, "theta": 0.0})
    log = synthetic_log("lagrange", truth, _scenario(1.2), quiet)
    with make_plant("lagrange", truth) as plant:
        run = simulate(plant, _scenario(1.2), truth)
    segs = segments(log, truth)
    assert len(segs) == 2
    unk = unknowns(truth, NAMES, log, clamped=False, segments=segs)
    starts = {"phi0": run.phi, "phi_dot0": run.phi_dot, "theta_dot0": run.theta_dot, "theta_zero": run.theta}
    with Problem("lagrange", truth, log, unk, actuation="motor", clamped=False, segments=segs,
                 noise={"phi": 1.0, "theta": 1.0}) as problem:
        z = np.array([(TRUTH[u.name] if u.fitted else starts[u.name.split("[")[0]][segs[u.segment][0]]) / u.scale
                      for u in problem.unknowns])
        assert np.max(np.abs(problem.predict(z)["phi"] - problem.measured["phi"])) < 1e-12


@pytest.mark.parametrize("names, params, bounds, message", [
    (["hub_static_Nm"], {}, {}, "give plant.hub_static_Nm a start > 0"),
    (["hub_coulomb_Nm", "hub_static_Nm"], {"hub_coulomb_Nm": 0.05}, {}, "fit one with the other held"),
    (["mu_phi"], {}, {"mu_phi": (-1.0, 5.0)}, "below 0"),
])
def test_a_fit_that_cannot_hold_its_physics_is_refused(names, params, bounds, message):
    log = _log(duration=0.1)
    with pytest.raises(FitError, match=message):
        unknowns(DEFAULT.replace(plant=params), names, log, clamped=False, bounds=bounds)


def test_bounds_may_name_the_section_and_out_must_be_a_folder(tmp_path, capsys):
    log = _log(duration=0.1)
    (u,) = [u for u in unknowns(DEFAULT, ["plant.If"], log, clamped=False, bounds={"plant.If": (0.2, 0.9)})
            if u.fitted]
    assert (u.name, u.lower, u.upper) == ("If", 0.2, 0.9)
    write_log(log, tmp_path / "log.csv")
    (tmp_path / "file").write_text("", encoding="utf-8")
    assert cli(["identify", "--log", str(tmp_path / "log.csv"), "--fit", "If", "--simulator", "lagrange",
                "--out", str(tmp_path / "file")]) == 2
    assert "exists and is not a folder" in capsys.readouterr().err
