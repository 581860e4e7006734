"""The bars transfer to other unicycles: derived from each run, they are not Table 1's numbers.

On three unicycles far from Table 1 (examples/light.toml, heavy.toml, high-com.toml) every verdict is as expected
(the reference's notes say where its own motion is not what the scenario intends, e.g. a light frame whose wheel
would lift, and the contact engines are then expected to differ), while a 5 % error in any mass, inertia or
length of an engine is still flagged and named. The full study (every scenario, 5 s) is
``unicycle-xval compare --params examples/<name>.toml``; the test runs the four scenarios that span the behaviour
(the fast open-loop fall, the saturated motor, the clamped rig, the small angle) for 1 s: on each of the three
unicycles every pair's verdict and causes are those of a 2 s run (measured 2026-12-20), at half its cost.
"""

from __future__ import annotations

import dataclasses
import functools
from pathlib import Path

import pytest

from unicycle_xval.judge.compare import compare
from unicycle_xval.core.params import load_params
from unicycle_xval.core.scenarios import SCENARIOS
from unicycle_xval.core.simulators import SIMULATORS

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
UNICYCLES = ("light", "heavy", "high-com")
#: independent tests: spread over the cores one by one (tests/conftest.py)
SPREAD = True
SCENARIO_NAMES = ("fig7-open-loop", "fig8-closed-loop-motor", "fig14-clamped-30deg", "small-angle-5deg")


def _scenarios(duration: float = 1.0):
    return [dataclasses.replace(SCENARIOS[n], duration_s=duration) for n in SCENARIO_NAMES]


@functools.cache
def _params(name: str):
    return load_params(EXAMPLES / f"{name}.toml")


@pytest.mark.parametrize("unicycle", UNICYCLES)
def test_every_verdict_is_as_expected_on_another_unicycle(unicycle):
    comparison = compare(_scenarios(), list(SIMULATORS), params=_params(unicycle))
    unexpected = [(r.scenario, r.simulator, r.verdict, r.causes, r.metrics["max_abs_phi_err_deg"])
                  for r in comparison.results if not r.as_expected]
    assert unexpected == []
    # the plain integration error of the first-order engines is not flagged anywhere
    for r in comparison.results:
        if r.simulator in ("pybullet", "pymunk") and r.verdict == "flagged":
            assert {"slip", "lift-off"} & set(r.causes), (r.scenario, r.simulator, r.causes)


#: parameter -> the scenario where a 5 % error in it shows: the open-loop falls, where nothing corrects it (the
#: closed loop's feedback shrinks a parameter error: a 5 % error in If on the light unicycle moves the clamped
#: closed loop by 0.046 deg, under PyBullet's 0.05 deg bar there, and its open-loop swing by 0.92 deg, 8 x over)
MUTATIONS = {"mw": "fig7-open-loop", "Iw": "fig7-open-loop", "rw": "fig7-open-loop",
             "mf": "fig10-open-loop-clamped", "If": "fig10-open-loop-clamped", "rf": "fig10-open-loop-clamped"}
#: the terms a 5 % error in each parameter must be named by (at least one of them)
TERMS = {"mw": {"M[theta,theta]"}, "Iw": {"M[theta,theta]"}, "rw": {"M[theta,theta]", "M[theta,phi]"},
         "mf": {"M[phi,phi]", "G[phi]"}, "If": {"M[phi,phi]"}, "rf": {"M[phi,phi]", "G[phi]"}}


@pytest.mark.parametrize("unicycle", UNICYCLES)
@pytest.mark.parametrize("simulator", ["pybullet", "pymunk"])
def test_a_five_percent_error_is_flagged_and_named_on_another_unicycle(unicycle, simulator):
    """The first-order engines have the loosest bars (~3 x their integration error): if a 5 % error shows above
    theirs it shows above every engine's."""
    params = _params(unicycle)
    for key, scenario in MUTATIONS.items():
        wrong = params.replace(plant={key: 1.05 * getattr(params.plant, key)})
        (r,) = compare([dataclasses.replace(SCENARIOS[scenario], duration_s=1.0)], [simulator], params=params,
                       simulator_params={simulator: wrong}).results
        assert r.verdict == "flagged" and "model" in r.causes, (key, r.metrics["max_abs_phi_err_deg"], r.bars)
        assert TERMS[key] & {t.term for t in r.terms}, (key, [t.term for t in r.terms])


def test_mujocos_hub_friction_constraint_is_the_known_finding_on_the_other_unicycles():
    """fig14-coulomb-cogging at full length: MuJoCo's frictionloss constraint lets the hub creep where the exact
    stick-slip holds it, beyond the ideal-rolling model's 1e-3 deg ceiling on the heavy unicycle (5.9e-3 deg)
    though under its bar on Table 1 (9e-5 deg): flagged as the known finding there, agreeing here, both as
    expected; its neighbour, the hub-free closed loop, is not covered by it."""
    from unicycle_xval.core.params import DEFAULT

    sc = SCENARIOS["fig14-coulomb-cogging"]
    (heavy,) = compare([sc], ["mujoco"], params=_params("heavy")).results
    assert heavy.verdict == "flagged" and heavy.as_expected and "Known discrepancy" in heavy.diagnosis
    assert "frictionloss" in heavy.expected_reason
    (table1,) = compare([sc], ["mujoco"], params=DEFAULT).results
    assert table1.verdict == "agree" and table1.as_expected
    (clamped,) = compare([SCENARIOS["fig14-clamped-30deg"]], ["mujoco"], params=_params("heavy")).results
    assert clamped.verdict == "agree" and clamped.expected == "agree"
