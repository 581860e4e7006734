"""MuJoCo's hidden defaults (``MujocoPlant.HIDDEN_DEFAULTS``, the option ``restore``): restoring one changes that
setting, and only it, to MuJoCo's own value, read back from the compiled model (or, for the contact priority,
from the contact MuJoCo builds); nothing restored is the suite's setup exactly; ``"all"`` (``--profile
defaults``) builds and runs."""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest

from unicycle_xval.engines.mujoco_model import DEFAULT_IMPRATIO, DEFAULT_TIMESTEP, FRICTION_SOLIMP
from unicycle_xval.engines.mujoco import MujocoPlant
from unicycle_xval.core.loop import simulate
from unicycle_xval.core.params import DEFAULT
from unicycle_xval.core.scenarios import SCENARIOS

NAMES = [d.name for d in MujocoPlant.HIDDEN_DEFAULTS]
SOLIMP = (0.9, 0.95, 0.001, 0.5, 2.0)  # MuJoCo's default solimp (equality, geom, joint friction)


def _tyre(m: mujoco.MjModel) -> int:
    return m.geom("tyre").id


def settings(plant: MujocoPlant) -> dict[str, object]:
    """Each hidden default's setting as the compiled model holds it."""
    m = plant.model
    tyre = _tyre(m)
    return {"timestep": float(m.opt.timestep),
            "integrator-euler": int(m.opt.integrator),
            "solver-tolerance": float(m.opt.tolerance),
            "equality-solref": tuple(np.unique(m.eq_solref, axis=0).ravel()),
            "equality-solimp": tuple(np.unique(m.eq_solimp, axis=0).ravel()),
            "frictionloss-solref": tuple(np.unique(m.dof_solref, axis=0).ravel()),
            "frictionloss-solimp": tuple(np.unique(m.dof_solimp, axis=0).ravel()),
            "pyramidal-cone": int(m.opt.cone),
            "impratio": float(m.opt.impratio),
            "contact-solref": tuple(m.geom_solref[tyre]),
            "contact-solimp": tuple(m.geom_solimp[tyre]),
            "contact-priority": int(m.geom_priority[tyre])}


#: MuJoCo's own value of each (4.0.1; the engine_value of each HiddenDefault). The time step: MuJoCo's 2 ms does
#: not divide the 1 ms control interval, so one step per interval.
ENGINE = {"timestep": 1e-3,
          "integrator-euler": int(mujoco.mjtIntegrator.mjINT_EULER),
          "solver-tolerance": 1e-8,
          "equality-solref": (0.02, 1.0),
          "equality-solimp": SOLIMP,
          "frictionloss-solref": (0.02, 1.0),
          "frictionloss-solimp": SOLIMP,
          "pyramidal-cone": int(mujoco.mjtCone.mjCONE_PYRAMIDAL),
          "impratio": 1.0,
          "contact-solref": (0.02, 1.0),
          "contact-solimp": SOLIMP,
          "contact-priority": 0}

#: The suite's (today's) settings, mujoco-contact.
SUITE = {"timestep": DEFAULT_TIMESTEP,
         "integrator-euler": int(mujoco.mjtIntegrator.mjINT_RK4),
         "solver-tolerance": 1e-12,
         "equality-solref": (2 * DEFAULT_TIMESTEP, 1.0),
         "equality-solimp": (0.9999, 0.9999, 0.001, 0.5, 2.0),
         "frictionloss-solref": (2 * DEFAULT_TIMESTEP, 1.0),
         "frictionloss-solimp": FRICTION_SOLIMP,
         "pyramidal-cone": int(mujoco.mjtCone.mjCONE_ELLIPTIC),
         "impratio": DEFAULT_IMPRATIO,
         "contact-solref": (0.002, 1.0),
         "contact-solimp": (0.99, 0.999, 0.0001, 0.5, 2.0),
         "contact-priority": 1}

#: What else a restored default moves, by the suite's own rule: the constraints' time constant is 2 x the step.
ALSO = {"timestep": {"equality-solref": (2e-3, 1.0), "frictionloss-solref": (2e-3, 1.0)}}


def _same(a, b) -> bool:
    return np.allclose(np.asarray(a, float), np.asarray(b, float), rtol=1e-12, atol=0.0)


def test_the_list_is_the_readbacks():
    assert NAMES == list(ENGINE) == list(SUITE)
    for d in MujocoPlant.HIDDEN_DEFAULTS:
        assert d.source.startswith("https://mujoco.readthedocs.io/") and d.engine_value != d.suite_value


def test_the_engine_values_are_mujocos_own():
    """What a model that says nothing gets, from the installed MuJoCo (a newer one that changes a default fails
    here)."""
    spec = mujoco.MjSpec()
    o, d = spec.option, spec.default
    assert (o.timestep, o.integrator, o.tolerance, o.cone, o.impratio, o.noslip_iterations) == (
        0.002, mujoco.mjtIntegrator.mjINT_EULER, 1e-8, mujoco.mjtCone.mjCONE_PYRAMIDAL, 1.0, 0)
    for solref in (d.equality.solref, d.joint.solref_friction, d.geom.solref):
        assert tuple(solref) == (0.02, 1.0)
    for solimp in (d.equality.solimp, d.joint.solimp_friction, d.geom.solimp):
        assert _same(solimp, SOLIMP)
    assert d.geom.priority == 0


@pytest.mark.parametrize("contact", [False, True], ids=["mujoco", "mujoco-contact"])
def test_nothing_restored_is_the_suites_setup(contact):
    plant, empty = MujocoPlant(DEFAULT, contact=contact), MujocoPlant(DEFAULT, contact=contact, restore=())
    assert plant.restored == empty.restored == frozenset()
    got = settings(plant)
    suite = dict(SUITE)
    if not contact:  # no scene: MuJoCo's own cone and impratio stand (and nothing collides)
        suite["pyramidal-cone"], suite["impratio"] = ENGINE["pyramidal-cone"], ENGINE["impratio"]
    for name, value in suite.items():
        assert _same(got[name], value), name
    assert settings(empty) == got
    assert plant.timestep == DEFAULT_TIMESTEP and plant.substeps == 4


@pytest.mark.parametrize("name", NAMES)
def test_restoring_one_default_changes_that_setting_alone(name):
    suite = settings(MujocoPlant(DEFAULT, contact=True))
    plant = MujocoPlant(DEFAULT, contact=True, restore=(name,))
    assert plant.restored == {name}
    got = settings(plant)
    assert _same(got[name], ENGINE[name]) and not _same(suite[name], ENGINE[name])
    expected = {**suite, name: ENGINE[name], **ALSO.get(name, {})}
    for key, value in expected.items():
        assert _same(got[key], value), (name, key)


@pytest.mark.parametrize("name, option", [("timestep", {"timestep": 1e-4}), ("integrator-euler", {"integrator": "RK4"}),
                                          ("pyramidal-cone", {"cone": "elliptic"}), ("impratio", {"impratio": 50.0}),
                                          ("equality-solref", {"constraint_timeconst": 1e-3})])
def test_a_restored_default_wins_over_the_option(name, option):
    plant = MujocoPlant(DEFAULT, contact=True, restore=(name,), **option)
    assert _same(settings(plant)[name], ENGINE[name])


def test_the_restored_step_is_the_largest_that_fits_the_control_interval():
    plant = MujocoPlant(DEFAULT, restore="timestep")
    assert plant.timestep == 1e-3 and plant.substeps == 1 and plant.model.opt.timestep == 1e-3
    slow = DEFAULT.replace(controller={"rate_hz": 250.0})  # a 4 ms interval: MuJoCo's 2 ms fits
    plant = MujocoPlant(slow, restore="timestep")
    assert plant.timestep == 2e-3 and plant.substeps == 2
    odd = DEFAULT.replace(controller={"rate_hz": 2000.0})  # 0.5 ms
    assert MujocoPlant(odd, restore="timestep").timestep == 5e-4


def test_the_contact_priority_restored_mixes_the_tyre_with_the_floor():
    """Priority 0 on both: MuJoCo averages the two geoms' solref and solimp (solmix 1 each) and takes the larger
    friction; with priority 1 the contact is the tyre's own."""
    for restore, solref in (((), (0.002, 1.0)), (("contact-priority",), ((0.002 + 0.02) / 2, 1.0))):
        plant = MujocoPlant(DEFAULT, contact=True, restore=restore)
        plant.reset(np.zeros(4), clamped=False, actuation="paper")
        d = plant.data
        assert d.ncon >= 1
        for i in range(d.ncon):
            assert _same(d.contact[i].solref, solref), restore
            assert d.contact[i].friction[0] == 1.0


def test_the_frictionloss_defaults_reach_the_hubs_dry_friction():
    """The hub's dry friction is the only frictionloss: restored, its constraint is MuJoCo's soft default, so a hub
    held below its friction limit creeps (a measured effect on a short clamped run)."""
    params = DEFAULT.replace(plant={"hub_coulomb_Nm": 10.0})
    sc = dataclasses.replace(SCENARIOS["fig14-clamped-30deg"], duration_s=0.2)
    creep = {}
    for restore in ((), ("frictionloss-solref", "frictionloss-solimp")):
        plant = MujocoPlant(params, restore=restore)
        hinge = plant._hinge
        assert plant.model.dof_frictionloss[hinge] == 10.0
        traj = simulate(plant, sc, params)
        creep[restore] = float(np.max(np.abs(traj.phi - traj.phi[0])))
    assert creep[("frictionloss-solref", "frictionloss-solimp")] > 100 * creep[()]


@pytest.mark.parametrize("contact", [False, True], ids=["mujoco", "mujoco-contact"])
def test_all_restored_builds_and_runs_fig8_for_a_second(contact):
    plant = MujocoPlant(DEFAULT, contact=contact, restore="all")
    assert plant.restored == set(NAMES)
    got = settings(plant)
    for name, value in ENGINE.items():
        assert _same(got[name], value), name
    sc = dataclasses.replace(SCENARIOS["fig8-closed-loop"], duration_s=1.0)
    traj = simulate(plant, sc, DEFAULT)
    assert len(traj.t) == 1001 and np.all(np.isfinite(traj.state))
    assert abs(traj.phi[-1]) < 0.1 * abs(traj.phi[0])  # still brought upright, if not as the suite's


def test_the_error_estimate_twin_keeps_the_defaults_and_halves_a_restored_step():
    plant = MujocoPlant(DEFAULT, contact=True, restore="all")
    options, ratio = plant.estimate_options()
    assert ratio == 0.5 and options["restored_timestep_scale"] == 0.5
    twin = MujocoPlant(DEFAULT, restore=tuple(sorted(plant.restored)), **options)
    assert twin.timestep == 5e-4 and twin.substeps == 2
    got = settings(twin)
    for name in ("integrator-euler", "solver-tolerance", "equality-solref", "pyramidal-cone", "impratio",
                 "contact-priority"):
        assert _same(got[name], ENGINE[name]), name
    assert _same(got["contact-solref"], (0.01, 1.0))  # the twin's finer contact: the time constant scaled too
