"""How the Drake plant is configured: its step, contact stiffness and relaxation time, every field of
``MultibodyPlantConfig``, Drake's hidden defaults and how to restore them, and the rolling constraint's rows.

Drake's hidden defaults, each set here (:data:`PLANT_CONFIG`, the geometry's properties) and read back by
``tests/test_drake.py`` (Drake 1.51.1's default -> what this plant uses):

- discrete approximation ``lagged`` -> ``sap`` (identical without contact; on fig8-closed-loop-motor lagged
  slips 6.3 um where SAP slips 0.61 um);
- contact model ``hydroelastic_with_fallback`` -> ``point`` (the same run here: the geometry has no
  hydroelastic properties, so it falls back; set so that it cannot change);
- SAP near-rigid threshold 1 -> 0 (1 replaces the stiff contact by SAP's near-rigid regularisation: the tyre
  sinks up to 30 um and slips 0.21 mm on fig8-closed-loop-motor, 0.12 mm and 0.83 mm at a 1 ms step);
- sampled output ports True -> False (the step is then a periodic discrete update on [q; v]);
- time step 1e-3 s -> ``timestep``;
- gravity (0, 0, -9.81) -> (0, 0, -g) from the parameters;
- point stiffness 1e6 N/m (SceneGraph's, on any geometry given none) -> ``contact_stiffness`` on both (1e6
  sinks the tyre 0.43 mm and, rolling on a radius shortened by half of that, it slips 3.1 mm);
- relaxation time 0.1 s per geometry -> ``contact_relaxation_time`` on both (1e-3 s gives the same phi and x
  to four digits: the tyre starts at its static sink);
- Coulomb friction 0.5 (SceneGraph's) -> ``friction`` on both;
- penetration allowance 1e-3 m -> 1e-3 m, stated (it only sizes geometry with no stiffness: here none);
- stiction tolerance 1e-4 m/s -> 1e-4 m/s, stated (SAP ignores it; TAMSI's regularisation);
- joint damping 0 -> mu_phi on ``pitch``, mu_theta on ``wheel_absolute``, 0 on the slides;
- joint limits: position, velocity and acceleration (-inf, inf) -> (-inf, inf), stated;
- no actuators, so no rotor (reflected) inertia; Hunt-Crossley dissipation is TAMSI's and lagged's, not SAP's;
- the coupler's compliance is Drake's near-rigid one (not settable).

Restoring (:data:`HIDDEN_DEFAULTS`; the option ``restore``, ``"all"`` for ``--profile defaults``): each named
default is put back as the installed pydrake has it (``MultibodyPlantConfig()``; for the geometry, the
property left out, so that SceneGraph's default is the one in force: :meth:`proximity_properties` with
``in_force``), and it wins over the option it conflicts with: ``timestep`` over the option ``timestep`` (1 ms,
one step per 1 ms control interval; the error-estimate twin scales it by ``restored_timestep_scale``),
``point-contact-stiffness`` over ``contact_stiffness``, ``default-friction`` over ``friction``. With
``sampled-output-ports`` the step is Drake's forced unrestricted update of the whole state (taken in a scratch
context and copied back: the run is the same bit for bit, the outputs sampled). On ``drake`` the contact
defaults change nothing: there is no geometry. Not listed, since the suite keeps Drake's value: the
relaxation time 0.1 s, the penetration allowance, the stiction tolerance, Hunt-Crossley dissipation 50 s/m
(lagged's and TAMSI's, SceneGraph's default on both geometries), the collision filters.
"""

from __future__ import annotations

import contextlib
import logging
import math
from typing import Any, Iterator

import numpy as np
from pydrake.multibody.plant import CoulombFriction, MultibodyPlantConfig

from ..core.params import Params
from ..core.plant import HiddenDefault

#: engine step [s]: 4 SAP steps per 1 ms control interval. First order: max |dphi| vs lagrange on fig8-closed-loop
#: 0.032 deg at 1 ms, 0.0080 deg here, 0.0032 deg at 0.1 ms (2.5x the cost of this step).
DEFAULT_TIMESTEP = 2.5e-4
#: point-contact stiffness of the tyre and of the ground, each [N/m] (in series: half of it). Table 1's weight
#: sinks the tyre 4.3e-8 m (2e-7 rw); SceneGraph's default, 1e6 N/m, sinks it 0.43 mm.
DEFAULT_CONTACT_STIFFNESS = 1e10
#: SAP's contact relaxation time of the tyre and of the ground, each [s] (summed: 0.2 s). Drake's own default.
DEFAULT_RELAXATION_TIME = 0.1

#: What the plant is configured with: every field of MultibodyPlantConfig (the timestep is the option's).
#: Drake's defaults (1.51) are in brackets.
PLANT_CONFIG: dict[str, Any] = {
    "discrete_contact_approximation": "sap",  # ["lagged"]: the SAP solver with its convex approximation
    "contact_model": "point",  # ["hydroelastic_with_fallback"]
    "sap_near_rigid_threshold": 0.0,  # [1.0]: 1 replaces a stiff contact by SAP's near-rigid regularisation
    "use_sampled_output_ports": False,  # [True]: the step becomes a periodic discrete update on [q; v]
    "penetration_allowance": 1e-3,  # [1e-3] m: sizes only the stiffness of geometry given none (here: none)
    "stiction_tolerance": 1e-4,  # [1e-4] m/s: TAMSI's; SAP ignores it
    "contact_surface_representation": "polygon",  # ["polygon"]: hydroelastic only
    "adjacent_bodies_collision_filters": True,  # [True]: the tyre's parent is the carriage, not the world
}

_CONFIG_DOC = ("https://drake.mit.edu/pydrake/pydrake.multibody.plant.html#pydrake.multibody.plant.MultibodyPlantConfig"
               " (pydrake 1.51.1, MultibodyPlantConfig: \"The field names and defaults here match MultibodyPlant's "
               "defaults exactly, with the exception of time_step\")")
_PROXIMITY_DOC = ("https://drake.mit.edu/pydrake/pydrake.geometry.html#pydrake.geometry.DefaultProximityProperties "
                  "(SceneGraphConfig().default_proximity_properties: \"used as defaults when the geometry as added via "
                  "API calls or parsed from model files doesn't say anything more specific\")")

#: Drake's hidden defaults that the suite changes (``restore`` puts them back; ``"all"`` is ``--profile defaults``).
#: The values restored are read from the installed pydrake (``MultibodyPlantConfig()``, ``SceneGraphConfig()``).
HIDDEN_DEFAULTS: tuple[HiddenDefault, ...] = (
    HiddenDefault("timestep", "1 ms (MultibodyPlantConfig: one SAP step per 1 ms control interval)",
                  "0.25 ms (4 steps per control interval)",
                  f"{_CONFIG_DOC}; time_step: \"here we choose a nominal value (a discrete system, with a 1ms "
                  "periodic update)\""),
    HiddenDefault("discrete-contact-approximation", "lagged (SAP solver, lagged convex approximation)", "sap",
                  f"{_CONFIG_DOC}; MultibodyPlantConfig().discrete_contact_approximation == 'lagged'; "
                  "https://github.com/RobotLocomotion/drake/issues/21225: \"running kLagged would be ideal\""),
    HiddenDefault("contact-model", "hydroelastic_with_fallback (this geometry has no hydroelastic compliance: "
                                   "point contact)", "point",
                  f"{_CONFIG_DOC}; MultibodyPlantConfig().contact_model == 'hydroelastic_with_fallback'"),
    HiddenDefault("sap-near-rigid-threshold", "1.0 (SAP saturates a stiff contact's stiffness)", "0",
                  f"{_CONFIG_DOC}; sap_near_rigid_threshold: \"A value of 1.0 is a conservative choice ... this "
                  "might introduce artificial softening of the contact constraints\""),
    HiddenDefault("sampled-output-ports", "True (outputs sampled at the last step; the step an unrestricted "
                                          "update)", "False (a periodic discrete update on [q; v])",
                  f"{_CONFIG_DOC}; MultibodyPlantConfig().use_sampled_output_ports == True"),
    HiddenDefault("point-contact-stiffness", "1e6 N/m per geometry (SceneGraph's default: 5e5 N/m in series, "
                                             "the tyre sinks 0.43 mm)", "1e10 N/m each (5e9 in series)",
                  f"{_PROXIMITY_DOC}; point_stiffness 1e6"),
    HiddenDefault("default-friction", "Coulomb 0.5 (SceneGraph's default, static = dynamic)",
                  "mu_tyre (Table 1: 1.0) on the tyre and the ground",
                  f"{_PROXIMITY_DOC}; static_friction = dynamic_friction = 0.5"),
)


def restored_timestep(params: Params, scale: float = 1.0) -> float:
    """The step of ``restore="timestep"`` [s]: MultibodyPlantConfig's 1 ms where it divides the control interval,
    otherwise the largest step below it that does, times ``scale`` (the error-estimate run's)."""
    dt = params.controller.dt
    return dt / math.ceil(dt / MultibodyPlantConfig().time_step - 1e-9) * scale


#: Joint name -> its row of the rolling Jacobian d(q)/d(theta, phi) (slide_x's row is scaled by rw).
_ROWS = {"slide_x": (1.0, 0.0), "slide_z": (0.0, 0.0), "pitch": (0.0, 1.0), "wheel_absolute": (1.0, 0.0)}

Y_AXIS = np.array([0.0, 1.0, 0.0])

#: Drake's one warning for this model, on creating a context with a half-space: about deformable bodies, which the
#: unicycle has none of. Dropped while the plant is built, so that it does not stand among the tools' stderr lines.
_HARMLESS_WARNING = "Rigid (non-deformable) half spaces are not currently supported for deformable contact"


@contextlib.contextmanager
def _without_harmless_warning() -> Iterator[None]:
    def keep(record: logging.LogRecord) -> bool:
        return not record.getMessage().startswith(_HARMLESS_WARNING)

    logger = logging.getLogger("drake")
    logger.addFilter(keep)
    try:
        yield
    finally:
        logger.removeFilter(keep)


def rolling_jacobian(rw: float, joints: tuple[str, ...]) -> np.ndarray:
    """J with (joint positions) = J (theta, phi) for rolling without slip, rows in the order of ``joints``. Drake's
    wheel joint is absolute, so its row is (1, 0), not :mod:`~unicycle_xval.engines.planar`'s relative (1, -1)."""
    return np.array([[_ROWS[j][0] * (rw if j == "slide_x" else 1.0), _ROWS[j][1]] for j in joints])


def read_proximity(inspector: Any, geometry: Any) -> dict[str, Any]:
    """The proximity properties ``inspector`` (a SceneGraph inspector) holds for ``geometry``, as
    ``"group/property" -> value`` (a friction as its (static, dynamic) pair; a value pydrake cannot read, e.g. the
    hydroelastic compliance type, is left out)."""
    props = inspector.GetProximityProperties(geometry)
    out = {}
    for group in props.GetGroupNames():
        for prop in props.GetPropertiesInGroup(group):
            try:
                value = props.GetProperty(group, prop)
            except RuntimeError:  # a C++ value type pydrake does not bind
                continue
            if isinstance(value, CoulombFriction):
                value = (value.static_friction(), value.dynamic_friction())
            out[f"{group}/{prop}"] = value
    return out
