"""``unicycle-xval work-precision``: each engine's error against the exact reference and its cost, over its own
resolution; tested on a small case (two engines, 0.2 s), with the errors recomputed here by a route of the
test's own and the cheapest setting checked on hand-made points. No test times anything: the costs are only
required to be there and positive (the machines are shared and noisy)."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from unicycle_xval.cli.workprecision import main
from unicycle_xval.core.loop import simulate
from unicycle_xval.core.params import DEFAULT
from unicycle_xval.core.scenarios import SCENARIOS
from unicycle_xval.core.simulators import make_plant
from unicycle_xval.studies import workprecision as wp

SCENARIO = "fig14-clamped-30deg"
DURATION = 0.2


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    out = tmp_path_factory.mktemp("wp") / "out"
    code = main(["--simulator", "pymunk", "--simulator", "mujoco", "--scenario", SCENARIO, "--duration",
                 str(DURATION), "--out", str(out), "--quiet"])
    assert code == 0
    return out, json.loads((out / "work-precision.json").read_text())


def _own_error(simulator: str, **options) -> float:
    """max |phi - phi_ref| [deg] computed here: the engine and lagrange at dt/64, run by hand."""
    sc = dataclasses.replace(SCENARIOS[SCENARIO], duration_s=DURATION)
    params = sc.params_for(DEFAULT)
    with make_plant("lagrange", params, timestep=params.controller.dt / 64) as ref_plant:
        ref = simulate(ref_plant, sc, params)
    with make_plant(simulator, params, **options) as plant:
        traj = simulate(plant, sc, params)
    return float(np.degrees(np.max(np.abs(traj.phi - ref.phi))))


def test_the_command_writes_the_diagram_the_table_and_the_points(written):
    out, data = written
    assert (out / "work-precision.png").stat().st_size > 10_000
    md = (out / "work-precision.md").read_text()
    assert f"## {SCENARIO} ({DURATION:g} s)" in md and "| pymunk | timestep 0.1 ms (the suite's) |" in md
    (scenario,) = data["scenarios"]
    assert scenario["scenario"] == SCENARIO and scenario["duration_s"] == DURATION
    assert data["targets"] == {"max_abs_phi_err_deg": wp.TARGET_PHI_DEG, "max_abs_x_err_mm": wp.TARGET_X_MM}
    rows = {r["simulator"]: r for r in scenario["simulators"]}
    assert set(rows) == {"pymunk", "mujoco"}
    for name, row in rows.items():
        chosen = [p for p in row["points"] if p["chosen"]]
        assert len(chosen) == 1 and chosen[0] == row["chosen"], name
        for p in row["points"]:
            assert p["failed"] is None and p["cost_s_per_s"] > 0 and p["max_abs_phi_err_deg"] > 0, p


def test_the_errors_are_the_engines_own_against_the_exact_reference(written):
    """The chosen point's pitch error is the one a run by hand gives (the same engine, the same reference)."""
    _, data = written
    rows = {r["simulator"]: r for r in data["scenarios"][0]["simulators"]}
    for name in rows:
        assert rows[name]["chosen"]["max_abs_phi_err_deg"] == _own_error(name), name


def test_a_first_order_engine_halves_its_error_with_its_step(written):
    """Pymunk (semi-implicit Euler) on the clamped loop: each halving of the step halves the pitch error (the
    step axis really is the engine's step); MuJoCo's (RK4 with a soft clamp of time constant 2 x step: order 2)
    quarters."""
    _, data = written
    rows = {r["simulator"]: r for r in data["scenarios"][0]["simulators"]}
    for name, order in (("pymunk", 1), ("mujoco", 2)):
        steps = sorted((p for p in rows[name]["points"] if p["axis"] == "timestep"), key=lambda p: -p["value"])
        assert len(steps) >= 4
        for coarse, fine in zip(steps, steps[1:]):
            ratio = coarse["max_abs_phi_err_deg"] / fine["max_abs_phi_err_deg"]
            assert ratio == pytest.approx(2.0**order, rel=0.2), (name, coarse["value"], ratio)


def _point(phi, x, cost, failed=None, value=1.0):
    return wp.Point(wp.Setting("s", "timestep", value, {}, False), phi, x, cost, failed)


def test_the_cheapest_setting_is_the_least_costly_within_both_targets():
    points = [_point(1e-3, 1e-2, 1.0, value=1), _point(2e-2, 1e-3, 0.1, value=2),  # pitch over its target
              _point(1e-3, 0.5, 0.2, value=3),  # position over its target
              _point(5e-3, 5e-2, 0.5, value=4), _point(math.nan, math.nan, math.nan, "diverged", value=5)]
    assert wp.cheapest(points, phi_deg=0.01, x_mm=0.1).setting.value == 4
    assert wp.cheapest(points, phi_deg=1e-4, x_mm=0.1) is None
    assert wp.cheapest(points, phi_deg=1.0, x_mm=1.0).setting.value == 2


def test_each_engine_has_its_step_axis_and_the_contact_engines_their_knob():
    for name in wp.simulators():
        settings = wp.axes(name, DEFAULT)
        assert sum(s.chosen for s in settings) == 1, name
        chosen = next(s for s in settings if s.chosen)
        with make_plant(name, DEFAULT) as plant:
            assert chosen.axis == "timestep" and chosen.value == plant.timestep, name
        for s in settings:
            if s.axis == "timestep":
                assert DEFAULT.controller.dt / s.value == pytest.approx(round(DEFAULT.controller.dt / s.value))
    assert {s.axis for s in wp.axes("mujoco-contact", DEFAULT)} == {"timestep", "contact_timeconst_scale"}
    assert {s.axis for s in wp.axes("pymunk", DEFAULT)} == {"timestep"}


def test_a_setting_the_engine_refuses_is_a_result_not_a_crash():
    sc = dataclasses.replace(SCENARIOS[SCENARIO], duration_s=DURATION)
    ref = wp.reference(sc, DEFAULT)
    p = wp.measure(wp.Setting("pymunk", "timestep", 3e-4, {"timestep": 3e-4}, False), sc, DEFAULT, ref)
    assert p.failed and "does not divide the control interval" in p.failed and math.isnan(p.cost_s_per_s)
    assert p.to_json()["cost_s_per_s"] is None  # JSON has no NaN


@pytest.mark.parametrize("args, says", [
    (["--simulator", "nope"], "--simulator: unknown simulator 'nope'"),
    (["--scenario", "nope"], "--scenario: unknown scenario 'nope'"),
    (["--target-phi-deg", "0"], "--target-phi-deg: must be a finite number > 0"),
    (["--target-x-mm", "inf"], "--target-x-mm: must be a finite number > 0"),
    (["--repeat", "0"], "--repeat: must be a whole number >= 1"),
    (["--duration", "-1"], "--duration"),
])
def test_bad_input_is_one_line_and_writes_nothing(tmp_path, capsys, args, says):
    assert main([*args, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and says in err[0], err
    assert not (tmp_path / "o").exists()


def test_an_engine_that_refuses_the_unicycle_is_a_result(monkeypatch):
    """An engine whose plant cannot be built on these parameters gets one failed point with the reason; the other
    engines are measured as usual."""
    from unicycle_xval.engines import pymunk as pm

    def refuse(self):
        raise ValueError("a deliberate refusal")

    monkeypatch.setattr(pm.PymunkPlant, "_build", refuse)
    sc = dataclasses.replace(SCENARIOS[SCENARIO], duration_s=DURATION)
    (study,) = wp.run(["pymunk", "lagrange"], [sc], DEFAULT)
    (bad,) = study.points["pymunk"]
    assert bad.failed == "ValueError: a deliberate refusal" and bad.setting.chosen
    assert all(p.failed is None for p in study.points["lagrange"])
    md = wp.to_markdown([study], phi_deg=0.01, x_mm=0.1, command="test")
    assert "| pymunk | failed: ValueError: a deliberate refusal |" in md
    json.dumps(wp.to_json([study], phi_deg=0.01, x_mm=0.1), allow_nan=False)  # valid JSON: no NaN
