"""The fuzzer (``unicycle-xval fuzz``): what it draws, that its properties catch what they claim to catch (each by
a deliberate fault), and its fast profile over the whole pipeline, which must find nothing."""

from __future__ import annotations

import json
import math

import pytest
from hypothesis import given, settings

from unicycle_xval.cli import fuzz, fuzzcheck
from unicycle_xval.cli.draws import EXTRAS, Draw, read_case, strategy
from unicycle_xval.core.params import DEFAULT

DRAWN: list[Draw] = []


@settings(max_examples=300, derandomize=True, database=None, deadline=None)
@given(strategy())
def _collect(draw: Draw) -> None:
    DRAWN.append(draw)


def test_every_draw_is_a_physically_valid_unicycle_over_two_decades_around_table_1():
    _collect()
    params = [d.params() for d in DRAWN]  # raises ParameterError on an invalid one
    p0 = DEFAULT.plant
    for key in ("mw", "mf", "rf", "If", "Iw"):
        ratios = [getattr(p.plant, key) / getattr(p0, key) for p in params]
        assert min(ratios) < 0.2 and max(ratios) > 5.0, key  # at least two decades covered
    radii = [p.plant.rw for p in params]
    assert min(radii) < 0.06 and max(radii) > 0.35 and all(0.03 - 1e-9 <= r <= 0.5 + 1e-9 for r in radii)
    for p in params:  # inertias the shapes allow: a wheel at most a thin ring, a frame at most a point at rf
        assert p.plant.Iw <= p.plant.mw * p.plant.rw**2 and p.plant.If <= 1.01 * p.plant.mf * p.plant.rf**2
    assert {d.scenario for d in DRAWN} >= {"fig7-open-loop", "fig13-imu-300hz", "fig9-unpowered-hold"}
    assert {d.extra for d in DRAWN} == set(EXTRAS)
    assert any(d.sensor for d in DRAWN) and any("hub_coulomb_Nm" in d.plant for d in DRAWN)


def test_a_case_reads_back_as_it_was_written(tmp_path):
    draw = Draw(plant={"mf": 2.5, "rw": 0.08, "Iw": 0.0026}, controller={"rate_hz": 250.0}, sensor={"delay_s": 0.005},
                scenario="fig8-closed-loop", duration_s=None, extra="gym", alone="pymunk", check_jobs=True,
                simulators=("lagrange", "pymunk"))
    path = tmp_path / "case.toml"
    path.write_text(draw.case_toml("a comment\nover two lines"))
    assert read_case(path) == draw
    assert draw.params().plant.mf == 2.5 and math.isclose(draw.params().sensor.delay_s, 0.005)


def _small_draw(**changes) -> Draw:
    """A short run of a few simulators (the fuzzer itself runs them all)."""
    return Draw(**{"scenario": "fig7-open-loop", "duration_s": 0.2, "alone": "paper",
                   "simulators": ("paper", "mujoco", "pymunk"), **changes})


def test_an_exception_in_a_command_is_found(tmp_path, monkeypatch):
    import unicycle_xval.cli.compare as compare

    def broken(*args, **kwargs):
        raise RuntimeError("a deliberate fault")

    monkeypatch.setattr(compare, "write_outputs", broken)
    problems, outcome = fuzzcheck.check_compare(_small_draw(), _params(tmp_path), tmp_path)
    assert outcome.code is None and "a deliberate fault" in outcome.trace
    assert [p.kind for p in problems] == ["compare: traceback"]


def _params(folder):
    path = folder / "params.toml"
    path.write_text("")
    return path


def test_a_report_part_that_fails_is_said_in_the_report_and_the_run_goes_on(tmp_path, monkeypatch):
    """A failure inside one extra (here the claims, by a deliberate fault) never takes the run down: the report is
    complete, says which part failed and why, summary.json holds the error, and the exit code is 1."""
    from unicycle_xval.studies.claims import ClaimsSection

    def broken(self, *args):
        raise ZeroDivisionError("a deliberate fault in the claims")

    monkeypatch.setattr(ClaimsSection, "to_json", broken)
    monkeypatch.setattr(ClaimsSection, "blocks", broken)
    problems, outcome = fuzzcheck.check_compare(_small_draw(), _params(tmp_path), tmp_path)
    assert outcome.code == 1, outcome.err
    assert "paper_claims could not be computed (ZeroDivisionError: a deliberate fault in the claims)" in outcome.err
    summary = json.loads((tmp_path / "compare" / "summary.json").read_text())
    assert summary["paper_claims"] == {"error": "ZeroDivisionError: a deliberate fault in the claims"}
    assert "paper_claims: not computed" in (tmp_path / "compare" / "report.md").read_text()
    assert len(summary["results"]) == 3  # every pair is in the report
    assert [p.kind for p in problems] == ["compare: section paper_claims failed"]


def test_a_verdict_without_a_physical_cause_is_found(tmp_path, monkeypatch):
    """A consistent engine given a deliberately 5 % heavier frame is flagged for the model: on a drawn unicycle no
    engine is expected to differ, so the fuzzer calls that an unexplained verdict and names the pair."""
    heavy = tmp_path / "heavy.toml"
    heavy.write_text(f"[plant]\nmf = {DEFAULT.plant.mf * 1.05!r}\n")
    real = fuzzcheck._compare_argv
    monkeypatch.setattr(fuzzcheck, "_compare_argv",
                        lambda *a: real(*a) + ["--simulator-params", f"mujoco={heavy}"])
    problems, outcome = fuzzcheck.check_compare(_small_draw(alone="pymunk"), _params(tmp_path), tmp_path)
    assert outcome.code == 1, outcome.err
    unexplained = [p for p in problems if p.kind == "compare: unexplained verdict"]
    assert len(unexplained) == 1 and "fig7-open-loop/mujoco flagged" in unexplained[0].detail


def test_a_pair_that_depends_on_the_others_is_found(tmp_path, monkeypatch):
    """State carried from one pair to the next (a deliberate counter in the reference's error estimate): the pair
    run alone gives other numbers than in the full run."""
    import unicycle_xval.judge.pairs as pairs

    real = pairs.PairRunner.run
    calls = {"n": 0}

    def carrying(self, *args, **kwargs):
        calls["n"] += 1
        result = real(self, *args, **kwargs)
        result.metrics["max_abs_phi_err_rad"] += 1e-12 * calls["n"]
        return result

    monkeypatch.setattr(pairs.PairRunner, "run", carrying)
    problems, _ = fuzzcheck.check_compare(_small_draw(alone="pymunk"), _params(tmp_path), tmp_path)
    assert "compare: depends on the other pairs" in [p.kind for p in problems]


def test_a_refusal_of_more_than_one_line_is_found():
    two = fuzzcheck.Outcome(2, "compare: error: one\ncompare: error: two\n")
    assert [p.kind for p in fuzzcheck._ended_well("compare", two)] == ["compare: refusal not one line"]
    one = fuzzcheck.Outcome(2, "compare: note: drake: left out of this run\ncompare: error: plant.mf: bad\n")
    assert fuzzcheck._ended_well("compare", one) == [] and fuzzcheck.refusal(one) == "compare: error: plant.mf: bad"


@pytest.mark.parametrize("argv, says", [(["--examples", "0"], "--examples"), (["--workers", "0"], "--workers"),
                                        (["--executor", "cloud"], "--executor")])
def test_bad_input_is_one_line(argv, says, capsys, tmp_path):
    assert fuzz.main([*argv, "--out", str(tmp_path / "f")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and says in err[0]


def test_the_fast_profile_finds_nothing(tmp_path, capsys):
    """The fuzzer's fast profile, derandomised (seed 0): three draws through compare (every simulator) and each
    draw's extra command. A failure here prints the smallest case; add it to examples/regressions."""
    out = tmp_path / "fuzz"
    code = fuzz.main(["--examples", "3", "--seed", "0", "--shrink-budget", "0", "--out", str(out), "--quiet"])
    data = json.loads((out / "fuzz.json").read_text())
    assert data["found"] == [] and code == 0, (out / "fuzz.md").read_text()
    assert data["examples"] == 3 and (out / "fuzz.md").is_file()
    assert data["failing_outputs"] is None  # nothing failed: no case's outputs are left behind


def test_a_simulator_refusing_a_valid_unicycle_is_found(tmp_path, monkeypatch):
    """A deliberate fault: MuJoCo's model builder refuses every plant. compare says so in one line (exit 2), and
    the fuzzer calls it a problem, since every drawn unicycle is valid."""
    import unicycle_xval.engines.mujoco_model as mm

    def refuse(*args, **kwargs):
        raise ValueError("a deliberate refusal")

    monkeypatch.setattr(mm, "apply_params", refuse)
    problems, outcome = fuzzcheck.check_compare(_small_draw(), _params(tmp_path), tmp_path)
    assert outcome.code == 2
    assert [p.kind for p in problems] == ["compare: a simulator refuses a valid unicycle"]
    assert "mujoco" in problems[0].detail and "a deliberate refusal" in problems[0].detail


def test_the_reference_refusing_a_plant_too_stiff_for_it_is_not_a_problem(tmp_path, monkeypatch):
    """Up front, in one line: what the issue asks of a plant the reference cannot resolve; an engine refusing it
    is a problem."""
    stiff = ("unicycle-xval compare: error: --simulator lagrange: plant: its fastest time scale, 2.8e-05 s (from "
             "If, mf, rf, g and the hub), would need 363 RK4 sub-steps per control interval, more than the 200 the "
             "analytic reference allows\n")
    monkeypatch.setattr(fuzzcheck, "run_command", lambda argv: fuzzcheck.Outcome(2, stiff))
    assert fuzzcheck.check_compare(_small_draw(), _params(tmp_path), tmp_path)[0] == []
    engine = stiff.replace("--simulator lagrange", "--simulator drake")
    monkeypatch.setattr(fuzzcheck, "run_command", lambda argv: fuzzcheck.Outcome(2, engine))
    (problem,) = fuzzcheck.check_compare(_small_draw(), _params(tmp_path), tmp_path)[0]
    assert problem.kind == "compare: a simulator refuses a valid unicycle" and problem.detail.startswith("--simulator drake")


def test_a_campaign_keeps_only_the_failing_cases_outputs(tmp_path, monkeypatch):
    """Each case writes a report (a few MB): a passing one is removed at once, a failing one kept for a look, and
    a campaign with nothing failing leaves no folder behind. (The check itself is a stand-in: no simulation.)"""
    def stand_in(failing):
        def check(draw, folder):
            folder.mkdir(parents=True)
            (folder / "report.md").write_text("a report")
            problems = [fuzzcheck.Problem("compare: deliberate", "a stand-in")] if failing(draw) else []
            return fuzzcheck.Checked(problems, 0)
        return check

    monkeypatch.setattr(fuzz, "check", stand_in(lambda d: False))
    clean = fuzz.campaign(3, 0, verbose=False, work=str(tmp_path / "clean"))
    assert clean.found == {} and clean.kept is None and not (tmp_path / "clean").exists()
    monkeypatch.setattr(fuzz, "check", stand_in(lambda d: d.scenario != "fig7-open-loop"))
    dirty = fuzz.campaign(20, 1, shrink_budget_s=0.0, verbose=False, work=str(tmp_path / "dirty"))
    assert list(dirty.found) == ["compare: deliberate"] and dirty.kept == str(tmp_path / "dirty")
    kept = list((tmp_path / "dirty").iterdir())
    assert kept and all((k / "report.md").is_file() for k in kept)
    smallest, _ = dirty.found["compare: deliberate"]
    assert smallest.scenario != "fig7-open-loop"  # Hypothesis's smallest failing case is one that fails
