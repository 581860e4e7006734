"""The ablation of hidden defaults and ``--profile defaults``, on the machinery (a simulator with a known hidden
default registered for the test) and on every engine's own list: each restored default is a real change the run
sees, named in the diagnosis."""

from __future__ import annotations

import dataclasses
import json

import pytest

from unicycle_xval.studies import ablation
from unicycle_xval.cli.compare import main as compare_main
from unicycle_xval.engines.analytic import AnalyticPlant
from unicycle_xval.core.params import DEFAULT, Params
from unicycle_xval.core.plant import HiddenDefault
from unicycle_xval.core.scenarios import SCENARIOS
from unicycle_xval.core.simulators import SIMULATORS, SimulatorSpec, available

DRAG = HiddenDefault("link-drag", "0.5 N m s/rad on the frame", "0", "the engine's manual, section 2")
SOFT = HiddenDefault("soft-joint", "none here (it changes nothing)", "0", "a code default")


class Dragged(AnalyticPlant):
    """The consistent model whose engine, out of the box, adds a viscous drag to the frame."""

    HIDDEN_DEFAULTS = (DRAG, SOFT)

    def __init__(self, params: Params, **options) -> None:
        restored = self.check_restore(options.get("restore", ()))
        if "link-drag" in restored:
            params = params.replace(plant={"mu_phi": params.plant.mu_phi + 0.5})
        super().__init__(params, **{"kind": "lagrange", **options})


@pytest.fixture
def dragged(monkeypatch):
    monkeypatch.setitem(SIMULATORS, "dragged", SimulatorSpec(
        "dragged", f"{__name__}:Dragged", "lagrange with a hidden drag", tags=frozenset({"analytic"}), order=4,
        tolerance={"factor": 3.0, "reason": "as lagrange"}))
    return "dragged"


SHORT = [dataclasses.replace(SCENARIOS[n], duration_s=1.0) for n in ("fig8-closed-loop", "fig14-clamped-30deg")]


def test_each_default_is_restored_alone_and_named(dragged):
    result = ablation.run([dragged], DEFAULT, scenarios=SHORT)
    rows = result.to_json()
    assert {(r["default"], r["scenario"]) for r in rows} == {(d, s.name) for d in ("link-drag", "soft-joint")
                                                            for s in SHORT}
    drag = [r for r in rows if r["default"] == "link-drag"]
    assert all(r["verdict"] == "flagged" and r["causes"][:2] == ["defaults", "model"] for r in drag)
    assert all(r["diagnosis"].startswith("With link-drag restored (0.5 N m s/rad on the frame; the suite: 0)")
               for r in drag)
    assert all(r["verdict"] == "agree" and r["max_abs_phi_err_deg"] == 0.0 for r in rows
               if r["default"] == "soft-joint")
    assert result.baseline == {(dragged, s.name): 0.0 for s in SHORT}  # nothing restored: the suite's own error
    worst = result.worst()
    assert [d.name for _, d, _ in worst] == ["link-drag", "soft-joint"]  # sorted by what each costs
    assert result.cause_of(dragged, "fig8-closed-loop").default is DRAG
    assert set(rows[0]) >= {"simulator", "default", "engine_value", "suite_value", "scenario",
                            "max_abs_phi_err_deg", "max_abs_x_err_m", "max_slip_m"}


def test_an_unknown_default_is_refused():
    with pytest.raises(ValueError, match="restore: 'nope' is not a hidden default of the analytic simulator"):
        Dragged(DEFAULT, restore=["nope"])
    assert Dragged.check_restore("all") == {"link-drag", "soft-joint"}


def test_profile_defaults_restores_every_default_and_says_which(dragged, tmp_path, capsys):
    out = tmp_path / "rep"
    code = compare_main(["--simulator", dragged, "--scenario", "fig8-closed-loop", "--duration", "1",
                         "--profile", "defaults", "--jobs", "1", "--quiet", "--out", str(out)])
    assert code == 0, capsys.readouterr().err  # flagged, and expected to be: the defaults are in force
    (r,) = json.loads((out / "summary.json").read_text())["results"]
    assert r["verdict"] == "flagged" and r["diagnosis_causes"][0] == "defaults"
    assert "out-of-the-box defaults (--profile defaults: link-drag, soft-joint;" in r["diagnosis"]
    assert "D[phi]" in {t["term"] for t in r["diagnosis_terms"]}
    summary = json.loads((out / "summary.json").read_text())
    assert summary["hidden_defaults"][dragged][0] == {"default": "link-drag", "engine_value": DRAG.engine_value,
                                                     "suite_value": "0", "source": "the engine's manual, section 2"}
    md = (out / "report.md").read_text()
    assert "## Hidden defaults in force (--profile defaults)" in md and "the engine's manual, section 2" in md


ENGINES = [n for n in SIMULATORS if available(n) is None and ablation.hidden_defaults(n)]


@pytest.mark.parametrize("simulator", ENGINES)
def test_every_engine_lists_its_defaults_with_a_source(simulator):
    defaults = ablation.hidden_defaults(simulator)
    names = [d.name for d in defaults]
    assert len(names) == len(set(names)) and len(names) >= 3
    for d in defaults:
        assert d.engine_value and d.suite_value and d.engine_value != d.suite_value and d.source, d


def test_the_engines_have_hidden_defaults():
    """Every engine adapter lists its hidden defaults (a new engine must too: see the README)."""
    engines = {n for n, s in SIMULATORS.items() if "analytic" not in s.tags and available(n) is None}
    assert engines and engines == set(ENGINES)


def test_the_ablation_command_writes_its_table_and_refuses_bad_input(dragged, tmp_path, capsys):
    from unicycle_xval.cli.ablation import main

    out = tmp_path / "abl"
    assert main(["--simulator", dragged, "--scenario", "fig8-closed-loop", "--scenario", "fig14-clamped-30deg",
                 "--duration", "1", "--jobs", "1", "--out", str(out)]) == 0
    captured = capsys.readouterr()
    assert "[6/6]" in captured.err  # each default and the suite's own setup, on each scenario
    assert captured.out.splitlines()[0].split()[:2] == [dragged, "link-drag"]  # the costliest first
    rows = json.loads((out / "ablation.json").read_text())
    assert len(rows) == 4 and {r["default"] for r in rows} == {"link-drag", "soft-joint"}
    md = (out / "ablation.md").read_text()
    assert "nothing restored there [deg]" in md and (out / "ablation.html").is_file()
    for argv, message in ((["--simulator", "lagrange"], "--simulator lagrange: has no hidden defaults to restore"),
                          (["--simulator", dragged, "--scenario", "fig99"], "--scenario: unknown scenario 'fig99'"),
                          (["--simulator", dragged, "--duration", "-1"], "--duration: must be a finite number"),
                          (["--simulator", dragged, "--jobs", "0"], "--jobs: must be a whole number >= 1")):
        assert main([*argv, "--out", str(tmp_path / "no"), "--quiet"]) == 2
        err = capsys.readouterr().err
        assert err.startswith("ablation.py: error: ") and message in err, err
    assert not (tmp_path / "no").exists()


#: A free and a clamped scenario, short; and Table 1 with dry friction at the hub (its friction constraint is then
#: read: no frictionloss default may be inert).
INERT_CASES = [(dataclasses.replace(SCENARIOS[n], duration_s=0.2), p)
               for n in ("fig8-closed-loop", "fig14-clamped-30deg")
               for p in (DEFAULT, DEFAULT.replace(plant={"hub_coulomb_Nm": 0.05, "hub_static_Nm": 0.08}))]


@pytest.mark.parametrize("simulator", ENGINES)
def test_a_default_declared_not_read_leaves_the_run_and_its_twin_the_same_bit_for_bit(simulator):
    """What the ablation does not run again (``Plant.inert_defaults``: the contact's settings without a contact,
    the equalities' with none active, the hub friction constraint's without dry friction; Drake's sampled output
    ports, and its contact model with no hydroelastic geometry) must be what restoring it does to the run: nothing,
    in the run (its diagnostics too) and in its error-estimate twin."""
    from unicycle_xval.core.loop import simulate
    from unicycle_xval.core.simulators import make_plant

    declared = set()
    for sc, params in INERT_CASES:
        with make_plant(simulator, params) as plant:
            inert = plant.inert_defaults(clamped=sc.clamped)
            twin_options, _ = plant.estimate_options()
            base = simulate(plant, sc, params)
        if params.plant.hub_coulomb_Nm > 0:
            assert not {"frictionloss-solref", "frictionloss-solimp"} & inert.keys()
        assert inert.keys() <= {d.name for d in ablation.hidden_defaults(simulator)}
        assert all(why for why in inert.values())
        with make_plant(simulator, params, **twin_options) as twin:
            base_twin = simulate(twin, sc, params)
        for name in inert:
            declared.add(name)
            with make_plant(simulator, params, restore=(name,)) as plant:
                run = simulate(plant, sc, params)
                options, _ = plant.estimate_options()
            with make_plant(simulator, params, restore=(name,), **options) as twin:
                run_twin = simulate(twin, sc, params)
            for a, b in ((run, base), (run_twin, base_twin)):
                assert a.state.tobytes() == b.state.tobytes() and a.x.tobytes() == b.x.tobytes(), (name, sc.name)
                assert {k: v.tobytes() for k, v in a.diagnostics.items()} == \
                    {k: v.tobytes() for k, v in b.diagnostics.items()}, (name, sc.name)
    assert declared, "every engine's contact settings are not read on the clamped rig"


def test_the_ablation_reports_a_default_not_read_as_the_suites_own_run():
    """On the clamped rig Pymunk's contact settings are not read: their rows are the suite's own result (its
    metrics exactly), not run again, and say why; a setting that is read is run."""
    sc = dataclasses.replace(SCENARIOS["fig14-clamped-30deg"], duration_s=0.2)
    result = ablation.run(["pymunk"], DEFAULT, scenarios=[sc])
    rows = {r.default.name: r.result for r in result.rows}
    assert set(rows) == {d.name for d in ablation.hidden_defaults("pymunk")}  # every row, as before
    base = result.baseline[("pymunk", sc.name)]
    for name in ("collision-slop", "shape-friction"):
        assert rows[name].metrics["max_abs_phi_err_deg"] == base and rows[name].verdict == "agree"
        assert "the suite's own run bit for bit, as it changes nothing here (no wheel-ground contact" in \
            rows[name].diagnosis and "defaults" not in rows[name].causes
    assert "changes nothing" not in rows["iterations"].diagnosis  # read on the rig: run
    # the work the benchmark reports: the baseline and the three defaults read, run; the two others not
    assert result.work["pairs_run"] == 1 + 3 and result.work["rows_not_run_again"] == 2
    assert result.work["run_s"] > 0 and result.work["estimate_s"] > 0
