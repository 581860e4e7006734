"""Explain a pair in words a user can act on, from numbers computed for this run.

For every pair the diagnosis measures, along the reference trajectory:

- **terms** (:func:`term_table`): each entry of ``M q_ddot + C + G + D = Q`` from the simulator's own API (M, C,
  G, the passive forces D, the input map of the motor torque Q) against the reference's, named where it differs
  beyond round-off, with the size, the scale and the growth law;
- **contact events** (:func:`contact_events`): lift-off (the tyre above the ground beyond every engine's
  resolution), signed penetration, slip; only where a wheel touches the ground (never on the clamped rig);
- the per-step and shadow metrics the comparison adds (the one-interval map from reference states, and the
  reference's own sensitivity to a 1e-9 rad change of its start);
- the hub's creep (metric ``max_hub_creep_rad``): how far the simulator's hub turns while the reference's dry
  friction holds it stuck.

From these :func:`causes` names why a flagged pair differs (``model``, ``slip``, ``lift-off``, ``penetration``,
``integration``, ``constraint``, ``chaos``, ``stiction``; ``defaults`` (an engine run with hidden defaults
restored: the ablation, ``--profile defaults``), ``reference-failed`` and ``engine-failed`` are the comparison's)
and
:func:`explain` writes the text from the same list, so the two never contradict each other.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Mapping

import numpy as np

from .metrics import BY_KEY
from ..core.plant import DynamicsTerms, Plant
from .results import PairResult
from ..core.scenarios import Scenario
from .tolerances import Bar
from ..core.trajectory import Trajectory

#: A term differs when it is off by more than this fraction of the largest reference term of its kind along the
#: run: 1e6 x round-off, far below the 5 % errors the suite must name (and above PyBullet's 1e-9 kg carriages).
TERM_RTOL = 1e-6
#: At most this many states of the reference trajectory are used to evaluate the terms and the per-step parity.
TERM_SAMPLES = 200
#: The tyre has lifted off when it is this far above the ground [m]: above every engine's contact resolution
#: (MuJoCo's static sink 0.2 um, Bullet's 1e-9 m, Pymunk's 10 um collision slop, which it starts sunk by).
LIFT_M = 1e-6
#: The tyre sinks "beyond its resolution" past this fraction of the tyre radius: the rolling radius is then off by
#: more than the slip bar allows.
PENETRATION_PER_RW = 2.5e-4
#: An ideal constraint holds when its residual stays below this [m].
CONSTRAINT_M = 1e-6
#: A flagged pair whose error stays within this multiple of (the reference's amplification of a perturbation) x
#: (the simulator's largest one-interval error) is put down to the trajectory's sensitivity (``chaos``).
CHAOS_MULTIPLE = 10.0
#: The perturbation of the shadow run [rad].
SHADOW_RAD = 1e-9

CAUSES = ("model", "slip", "lift-off", "penetration", "integration", "constraint", "chaos", "stiction", "defaults",
          "reference-failed", "engine-failed")

_ENTRIES: dict[str, Callable[[DynamicsTerms, float], float]] = {
    "M[theta,theta]": lambda t, tau: t.M[0, 0],
    "M[theta,phi]": lambda t, tau: t.M[0, 1],
    "M[phi,phi]": lambda t, tau: t.M[1, 1],
    "C[theta]": lambda t, tau: t.C[0],
    "C[phi]": lambda t, tau: t.C[1],
    "G[theta]": lambda t, tau: t.G[0],
    "G[phi]": lambda t, tau: t.G[1],
    "D[theta]": lambda t, tau: t.D[0],
    "D[phi]": lambda t, tau: t.D[1],
    "Q[theta]": lambda t, tau: t.B[0] * tau,
    "Q[phi]": lambda t, tau: t.B[1] * tau,
}
TERMS: tuple[str, ...] = tuple(_ENTRIES)
_PHI_ROW = ("M[phi,phi]", "C[phi]", "G[phi]", "D[phi]", "Q[phi]")
_UNITS = {"M": "kg m^2", "C": "N m", "G": "N m", "D": "N m", "Q": "N m"}
_WHAT = {"M": "mass matrix", "C": "velocity terms", "G": "gravity", "D": "the passive forces",
         "Q": "the motor torque's generalised force"}

# Shapes a difference may follow, in (phi, phi_dot, theta_dot, tau). The best one-coefficient fit is named.
_SHAPES: dict[str, Callable[..., np.ndarray]] = {
    "a constant": lambda p, pd, td, tau: np.ones_like(p),
    "cos(phi)": lambda p, pd, td, tau: np.cos(p),
    "sin(phi)": lambda p, pd, td, tau: np.sin(p),
    "sin^2(phi)": lambda p, pd, td, tau: np.sin(p) ** 2,
    "cos^2(phi)": lambda p, pd, td, tau: np.cos(p) ** 2,
    "phi_dot^2 sin(phi)": lambda p, pd, td, tau: pd**2 * np.sin(p),
    "phi_dot^2 sin(phi) cos(phi)": lambda p, pd, td, tau: pd**2 * np.sin(p) * np.cos(p),
    "phi_dot": lambda p, pd, td, tau: pd,
    "theta_dot": lambda p, pd, td, tau: td,
    "theta_dot - phi_dot": lambda p, pd, td, tau: td - pd,
    "tau": lambda p, pd, td, tau: tau,
}


def growth_shape(diff: np.ndarray, phi: np.ndarray, phi_dot: np.ndarray, theta_dot: np.ndarray | None = None,
                 tau: np.ndarray | None = None, *, min_r2: float = 0.999) -> str | None:
    """The shape in :data:`_SHAPES` that explains ``diff`` (R^2 >= ``min_r2`` with one coefficient), or None."""
    ss = float(diff @ diff)
    if ss == 0.0:
        return None
    theta_dot = np.zeros_like(phi) if theta_dot is None else theta_dot
    tau = np.zeros_like(phi) if tau is None else tau
    best, best_r2 = None, min_r2
    for name, shape in _SHAPES.items():
        basis = shape(phi, phi_dot, theta_dot, tau)
        bb = float(basis @ basis)
        if bb == 0.0:
            continue
        k = float(diff @ basis) / bb
        r2 = 1.0 - float(((diff - k * basis) ** 2).sum()) / ss
        if r2 >= best_r2:
            best, best_r2 = name, r2
    return best


def samples(ref: Trajectory) -> np.ndarray:
    """The indices of at most :data:`TERM_SAMPLES` states spread evenly over the reference trajectory."""
    return np.unique(np.linspace(0, len(ref) - 1, min(TERM_SAMPLES, len(ref))).round().astype(int))


@dataclass(frozen=True)
class TermDiff:
    """One term of the equations of motion that differs along the reference trajectory."""

    term: str
    max_abs_diff: float
    scale: float  # the largest size of the reference's terms of this kind along the run
    at_t_s: float
    grows_as: str | None = None

    def to_json(self) -> dict[str, Any]:
        return {"term": self.term, "max_abs_diff": self.max_abs_diff, "scale": self.scale, "at_t_s": self.at_t_s,
                "grows_as": self.grows_as}

    def sentence(self, ref: Trajectory, k: int) -> str:
        kind = self.term[0]
        unit = _UNITS[kind]
        law = f", growing as {self.grows_as}" if self.grows_as else ""
        return (f"{self.term} ({_WHAT[kind]}) differs by up to {self.max_abs_diff:.3g} {unit} at t = "
                f"{self.at_t_s:.3f} s, phi = {math.degrees(ref.phi[k]):.1f} deg (the reference's {kind} terms "
                f"reach {self.scale:.3g} {unit}){law}")


def term_table(sim: Plant, ref_plant: Plant, ref: Trajectory, scenario: Scenario) -> list[TermDiff] | None:
    """Every term that differs along ``ref`` beyond :data:`TERM_RTOL` of its kind's scale; None when either side
    exposes no terms (see :func:`acceleration_differences`). On the clamped rig only the phi row acts."""
    idx = samples(ref)
    actuation = scenario.actuation
    sim_terms = [sim.terms(ref.state[k], actuation=actuation) for k in idx]
    ref_terms = [ref_plant.terms(ref.state[k], actuation=actuation) for k in idx]
    if any(t is None for t in sim_terms + ref_terms):
        return None
    taus = ref.tau[idx]
    names = list(TERMS)
    if any(t.D is None or t.B is None for t in sim_terms + ref_terms):  # a plugin with M, C, G only
        names = [n for n in names if n[0] in "MCG"]
    values = {n: (np.array([_ENTRIES[n](t, tau) for t, tau in zip(sim_terms, taus)]),
                  np.array([_ENTRIES[n](t, tau) for t, tau in zip(ref_terms, taus)])) for n in names}
    # Each kind's scale is over both rows, even where only the phi row is named (a term that is zero along the
    # run, e.g. C[phi] of the consistent model, is judged against the size of its kind, not against zero).
    scale = {kind: max([float(np.max(np.abs(r))) for n, (_, r) in values.items() if n[0] == kind] + [1e-300])
             for kind in "MCGDQ"}
    found = []
    for name, (got, want) in values.items():
        if scenario.clamped and name not in _PHI_ROW:
            continue
        diff = got - want
        worst = int(np.argmax(np.abs(diff)))
        kind = name[0]
        if abs(diff[worst]) <= TERM_RTOL * scale[kind]:
            continue
        shape = growth_shape(diff, ref.phi[idx], ref.phi_dot[idx], ref.theta_dot[idx], taus)
        found.append(TermDiff(name, float(abs(diff[worst])), scale[kind], float(ref.t[idx[worst]]), shape))
    return found


def acceleration_differences(sim: Plant, ref_plant: Plant, ref: Trajectory, scenario: Scenario) -> list[str] | None:
    """Sentences naming the accelerations that differ along ``ref``, for a simulator with no terms but its
    accelerations; None when it has neither. On the clamped rig only phi_ddot."""
    idx = samples(ref)
    a_sim = [sim.accelerations(ref.state[k], ref.tau[k], actuation=scenario.actuation) for k in idx]
    a_ref = [ref_plant.accelerations(ref.state[k], ref.tau[k], actuation=scenario.actuation) for k in idx]
    if any(a is None for a in a_sim) or any(a is None for a in a_ref):
        return None
    diff = np.array(a_sim) - np.array(a_ref)
    scale = max(1e-300, float(np.max(np.abs(a_ref))))
    found = []
    for j, name in enumerate(("theta_ddot", "phi_ddot")):
        if scenario.clamped and name == "theta_ddot":
            continue
        worst = int(np.argmax(np.abs(diff[:, j])))
        if abs(diff[worst, j]) > 1e-4 * scale:  # one small engine step is first-order accurate, not exact
            found.append(f"{name} differs by up to {abs(diff[worst, j]):.3g} rad/s^2 "
                         f"({abs(diff[worst, j]) / scale:.1%} of the largest acceleration)")
    return found


@dataclass(frozen=True)
class ContactEvents:
    """What the tyre did on the ground over one run (contact simulators, wheel free)."""

    max_slip_m: float
    slip_at_t_s: float
    max_penetration_m: float  # signed: the deepest sink (negative if the tyre never touched)
    min_penetration_m: float  # signed: negative when the tyre rose above the ground
    lift_off_t_s: float | None  # first time the tyre was LIFT_M above the ground
    lift_off_duration_s: float
    lift_off_height_m: float

    def to_json(self) -> dict[str, Any]:
        return dict(self.__dict__)


def contact_events(traj: Trajectory, scenario: Scenario) -> ContactEvents | None:
    """The slip, penetration and lift-off of ``traj``; None when the simulator has no contact diagnostics or the
    wheel is clamped (no wheel-ground contact)."""
    d = traj.diagnostics
    if scenario.clamped or "slip_m" not in d or "penetration_m" not in d:
        return None
    slip, pen = np.abs(d["slip_m"]), d["penetration_m"]
    k = int(np.argmax(slip))
    lifted = pen < -LIFT_M
    first = None
    if np.any(lifted):
        first = float(traj.t[int(np.argmax(lifted))])
    dt = float(traj.t[1] - traj.t[0]) if len(traj) > 1 else 0.0
    return ContactEvents(float(slip[k]), float(traj.t[k]), float(np.max(pen)), float(np.min(pen)), first,
                         float(np.count_nonzero(lifted)) * dt, float(max(0.0, -np.min(pen))))


def causes(result: PairResult, terms: list[TermDiff] | None, accel: list[str] | None,
           events: ContactEvents | None, bars: Mapping[str, Bar], rw: float, *,
           hub_friction: bool = True) -> list[str]:
    """Why a flagged pair differs, from the numbers (see the module docstring); [] for a pair that agrees.
    ``hub_friction``: whether the reference's hub has dry friction or cogging; without, its hub is never stuck
    (a settled frame only looks so), and the hub's creep names nothing."""
    if result.verdict == "failed":
        return ["engine-failed"]
    if result.verdict != "flagged":
        return []
    m = result.metrics
    found = []
    if terms or accel:
        found.append("model")
    if events is not None:
        slip_bar = bars.get("max_abs_slip_m")
        if slip_bar is not None and events.max_slip_m > slip_bar.bound:
            found.append("slip")
        if events.lift_off_t_s is not None:
            found.append("lift-off")
        if events.max_penetration_m > PENETRATION_PER_RW * rw:
            found.append("penetration")
    if m.get("max_abs_constraint_residual_m", 0.0) > CONSTRAINT_M:
        found.append("constraint")
    phi_bar = bars.get("max_abs_phi_err_deg")
    if hub_friction and phi_bar is not None and math.degrees(m.get("max_hub_creep_rad", 0.0)) > phi_bar.bound:
        found.append("stiction")
    if not found:
        over = [b for b in bars.values() if b.source == "derived" and math.isfinite(b.parts.get("ceiling", math.inf))
                and b.bound >= b.parts["ceiling"]]
        amplification = m.get("shadow_max_abs_phi_err_rad", 0.0) / SHADOW_RAD
        sensitive = CHAOS_MULTIPLE * amplification * m.get("max_step_phi_err_rad", 0.0)
        if over:
            found.append("integration")
        elif m.get("max_abs_phi_err_rad", 0.0) <= sensitive and amplification > 1e3:
            found.append("chaos")
        else:
            found.append("integration")
    return found


def explain(result: PairResult, ref: Trajectory, scenario: Scenario, causes_: list[str], terms: list[TermDiff] | None,
            accel: list[str] | None, events: ContactEvents | None, bars: Mapping[str, Bar],
            known: str | None) -> str:
    """The diagnosis text of a flagged (or failed) pair, written from ``causes_`` and the numbers behind them."""
    m = result.metrics
    sentences = []
    if result.first_exceedance is not None:
        t, key = result.first_exceedance
        sentences.append(f"{BY_KEY[key].quantity} leaves its bar first, at t = {t:.3f} s")
    sentences.append(f"max |dphi| = {m['max_abs_phi_err_deg']:.3g} deg (bar "
                     f"{bars['max_abs_phi_err_deg'].bound:.3g} deg), max |dx| = {m['max_abs_x_err_m'] * 1e3:.3g} mm "
                     f"(bar {bars['max_abs_x_err_m'].bound * 1e3:.3g} mm)")
    idx = samples(ref)
    if "model" in causes_:
        rows = " (the wheel is clamped, so only the phi row acts)" if scenario.clamped else ""
        if terms:
            parts = [d.sentence(ref, int(idx[np.argmin(np.abs(ref.t[idx] - d.at_t_s))])) for d in terms]
            sentences.append("the equations of motion differ along the reference trajectory" + rows + ": "
                             + "; ".join(parts))
        else:
            sentences.append("the dynamics differ along the reference trajectory: " + "; ".join(accel or []))
    if events is not None:
        if "slip" in causes_:
            sentences.append(f"the wheel slips: |x - rw theta| reaches {events.max_slip_m * 1e3:.3g} mm at t = "
                             f"{events.slip_at_t_s:.3f} s, beyond the {bars['max_abs_slip_m'].bound * 1e3:.3g} mm "
                             "slip bar")
        if "lift-off" in causes_:
            sentences.append(f"the wheel lifts off the ground at t = {events.lift_off_t_s:.3f} s, by up to "
                             f"{events.lift_off_height_m * 1e3:.3g} mm, for {events.lift_off_duration_s:.3f} s in "
                             "all (the reference's wheel cannot leave the ground)")
        if "penetration" in causes_:
            sentences.append(f"the tyre sinks {events.max_penetration_m * 1e3:.3g} mm into the ground, so it rolls on "
                             "a smaller radius")
        if not {"slip", "lift-off", "penetration"} & set(causes_):
            sentences.append(f"the wheel rolls without slipping (|x - rw theta| <= {events.max_slip_m * 1e3:.3g} mm)"
                             f" and stays on the ground (penetration {events.min_penetration_m * 1e3:.3g} to "
                             f"{events.max_penetration_m * 1e3:.3g} mm)")
    if "constraint" in causes_:
        sentences.append(f"the ideal constraint's residual reaches "
                         f"{m['max_abs_constraint_residual_m'] * 1e3:.3g} mm")
    if "stiction" in causes_:
        sentences.append(f"the hub creeps: where the reference's hub is stuck (its dry friction holds), the "
                         f"simulator's turns by {math.degrees(m['max_hub_creep_rad']):.3g} deg in all, beyond the "
                         f"{bars['max_abs_phi_err_deg'].bound:.3g} deg bar (a dry friction solved as a soft "
                         "constraint or a force-limited motor slides a little under any load)")
    if "integration" in causes_:
        step = m.get("max_step_phi_err_rad")
        extra = f"; one interval from the reference's states is off by up to {step:.3g} rad" if step is not None else ""
        lead = ("the terms of the equations of motion agree" + ("" if scenario.clamped else
                                                                " and the wheel rolls as the reference's")
                + ": the difference is the engine's integration")
        capped = [b for b in bars.values() if b.source == "derived" and b.key in m and m[b.key] > b.bound
                  and b.parts.get("factor", 0.0) * b.parts.get("simulator", 0.0) >= b.parts.get("ceiling", math.inf)]
        if capped:  # its own estimate, times the factor, is past the most this simulator may differ by
            b = capped[0]
            unit, scale = ("mm", 1e3) if b.key == "max_abs_x_err_m" else ("deg", 1.0)
            sentences.append(f"{lead}, as its own step-refinement estimate says: {b.parts['simulator'] * scale:.3g} "
                             f"{unit} on {BY_KEY[b.key].quantity}, which x{b.parts['factor']:g} reaches past the "
                             f"{b.parts['ceiling'] * scale:.3g} {unit} this simulator may differ by at most, so its "
                             "step is too coarse for this plant (refine it, and check its convergence order)" + extra)
        else:
            sentences.append(f"{lead}, larger than its own step-refinement estimate allows (refine its step, and "
                             "check its convergence order)" + extra)
    if "chaos" in causes_:
        amp = m["shadow_max_abs_phi_err_rad"] / SHADOW_RAD
        sentences.append(f"the terms agree and one interval from the reference's states is off by only "
                         f"{m['max_step_phi_err_rad']:.3g} rad, but the trajectory amplifies a change of its start "
                         f"{amp:.3g}-fold (shadow run): the difference is the trajectory's sensitivity, not a model "
                         "difference")
    if known is not None:
        sentences.append("known discrepancy: " + known.rstrip("."))
    return ". ".join(s[0].upper() + s[1:] for s in sentences if s) + "."
