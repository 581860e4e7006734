"""The paper's Section 7.2 hypotheses, answered: how the clamped -30 deg closed loop (Fig. 14) responds to the
IMU's delay and to the hub's Coulomb friction, per simulator, and the delay at which the loop loses stability.

The paper blames the physical MICYCLE's larger overshoot and the oscillations in its control signal on "a time
delay in the control system ... most likely the IMU" (300 Hz) and on "a significant amount of Coulomb friction in
the motor". Each row here is one run of ``fig14-clamped-30deg`` with the IMU at 300 Hz plus a delay, or with a hub
Coulomb friction, and its response figures:

- **overshoot** [deg]: the largest excursion past upright, away from the start;
- **settling time** [s]: from when |phi| stays within 2 % of the 30 deg start (None if it never does);
- **oscillations in u**: the number of sign changes of the control signal counted with a 1 % of u_max hysteresis
  (from above +1 V to below -1 V or back, for Table 3), so that the chatter of a u near zero is not counted;
- **final pitch** [deg]: where friction leaves it stuck.

The stability limit is found by bisection on the delay: the loop has lost stability when the frame passes
horizontal or its oscillation no longer decays, i.e. the largest |phi| over the run's last fifth is at least 90 %
of that over the fifth before it (:func:`decays`).
"""

from __future__ import annotations

import math
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from multiprocessing import get_context
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from ..core.loop import SimulationFailed, simulate
from ..judge.metrics import scenario_figures
from ..core.params import Params
from ..report.document import Block, Figure, Heading, Table, Text
from ..core.scenarios import SCENARIOS
from ..core.simulators import make_plant
from ..core.trajectory import Trajectory

SCENARIO = "fig14-clamped-30deg"
IMU_RATE_HZ = 300.0
#: The issue's ranges: delay 0 to 20 ms at 300 Hz; Coulomb friction from none to 10 % of the full-scale torque.
DELAYS_S: tuple[float, ...] = (0.0, 0.0025, 0.005, 0.01, 0.015, 0.02)
COULOMB_OF_FULL_SCALE: tuple[float, ...] = (0.0, 0.01, 0.02, 0.05, 0.1)
#: The u hysteresis of the oscillation count, as a fraction of u_max.
U_BAND = 0.01
#: The bisection's bracket and resolution [s].
DELAY_HI_S, DELAY_TOL_S = 0.2, 5e-4


@dataclass(frozen=True)
class Row:
    simulator: str
    kind: str  # "delay" or "coulomb"
    value: float  # [s] or [N m]
    overshoot_deg: float | None
    settling_time_s: float | None
    u_oscillations: int | None
    final_phi_deg: float | None
    error: str = ""

    def to_json(self) -> dict[str, Any]:
        return dict(self.__dict__)


def oscillations(u: np.ndarray, band: float) -> int:
    """Sign changes of ``u`` with hysteresis ``band``: crossings from above +band to below -band, or back."""
    state, count = 0, 0
    for v in u:
        side = 1 if v > band else (-1 if v < -band else 0)
        if side and side != state:
            count += state != 0
            state = side
    return count


def variant(params: Params, kind: str, value: float) -> Params:
    """The parameters of one row: the IMU at 300 Hz with ``value`` [s] of delay, or a hub Coulomb friction
    ``value`` [N m] (static equal to it) with the ideal sensor."""
    if kind == "delay":
        return params.replace(sensor={"rate_hz": IMU_RATE_HZ, "delay_s": value})
    return params.replace(plant={"hub_coulomb_Nm": value})


def _run(simulator: str, params: Params, duration_s: float | None = None) -> Trajectory:
    sc = SCENARIOS[SCENARIO]
    if duration_s is not None:
        import dataclasses

        sc = dataclasses.replace(sc, duration_s=duration_s)
    with make_plant(simulator, params) as plant:
        return simulate(plant, sc, params)


def one_row(simulator: str, params: Params, kind: str, value: float, duration_s: float | None = None) -> Row:
    p = variant(params, kind, value)
    try:
        traj = _run(simulator, p, duration_s)
    except (SimulationFailed, ValueError, RuntimeError) as exc:
        return Row(simulator, kind, value, None, None, None, None, error=" ".join(str(exc).split()))
    f = scenario_figures(traj, SCENARIOS[SCENARIO], p)
    return Row(simulator, kind, value, f["peak_overshoot_deg"], f["settling_time_s"],
               oscillations(traj.u, U_BAND * p.controller.u_max), f["final_phi_deg"])


#: "Still decays": the last fifth's largest |phi| is below this fraction of the fifth before it's (a limit cycle
#: of constant amplitude, where saturation holds an unstable loop, is not stable).
DECAY = 0.9
#: Below this |phi| [rad] the loop has settled (round-off, where comparing two fifths means nothing).
SETTLED_RAD = 1e-6


def decays(traj: Trajectory) -> bool:
    """The loop is stable on this run: the frame never passed horizontal, and it has settled or its oscillation
    still decays (the last fifth's largest |phi| is below :data:`DECAY` times the fifth before it's)."""
    n = len(traj) // 5
    tail, before = float(np.max(np.abs(traj.phi[-n:]))), float(np.max(np.abs(traj.phi[-2 * n:-n])))
    return float(np.max(np.abs(traj.phi))) < math.pi / 2 and (tail <= SETTLED_RAD or tail < DECAY * before)


def stability_delay(simulator: str, params: Params, *, hi: float = DELAY_HI_S, tol: float = DELAY_TOL_S,
                    duration_s: float | None = None) -> float | None:
    """The smallest IMU delay [s] (at 300 Hz) at which the clamped loop no longer settles, to ``tol``; None when it
    is still stable at ``hi``."""

    def stable(delay: float) -> bool:
        try:
            return decays(_run(simulator, variant(params, "delay", delay), duration_s))
        except (SimulationFailed, ValueError, RuntimeError):
            return False

    if stable(hi):
        return None
    lo = 0.0
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    return hi


@dataclass
class Study:
    """A report section (:class:`unicycle_xval.judge.results.Section`): ``summary.json`` key ``open_questions``."""

    rows: list[Row]
    limits: dict[str, float | None]  # simulator -> stability-limit delay [s]
    margin_s: float | None = None  # the linearisation's delay margin, where there is one
    key = "open_questions"

    def blocks(self, folder: Path) -> list[Block]:
        path = folder / "open-questions.png"
        plot(self, path)
        return blocks(self, path)

    def to_json(self) -> dict[str, Any]:
        return {"scenario": SCENARIO, "imu_rate_hz": IMU_RATE_HZ, "rows": [r.to_json() for r in self.rows],
                "stability_limit_delay_s": self.limits, "linear_delay_margin_s": self.margin_s}


def _task(args: tuple) -> Any:
    what, simulator, params, kind, value, duration = args
    if what == "row":
        return one_row(simulator, params, kind, value, duration)
    return stability_delay(simulator, params, duration_s=duration)


def run(simulators: Sequence[str], params: Params, *, delays_s: Sequence[float] = DELAYS_S,
        coulombs_Nm: Sequence[float] | None = None, limits: bool = True, jobs: int = 1,
        duration_s: float | None = None) -> Study:
    """Every row for every simulator (in ``jobs`` spawned processes when > 1), and each one's stability limit."""
    if coulombs_Nm is None:
        coulombs_Nm = [f * params.controller.tau_full_scale for f in COULOMB_OF_FULL_SCALE]
    tasks = [("row", s, params, "delay", d, duration_s) for s in simulators for d in delays_s]
    tasks += [("row", s, params, "coulomb", c, duration_s) for s in simulators for c in coulombs_Nm]
    tasks += [("limit", s, params, "", 0.0, duration_s) for s in simulators] if limits else []
    if jobs > 1:
        with ProcessPoolExecutor(jobs, mp_context=get_context("spawn")) as pool:
            out = list(pool.map(_task, tasks))
    else:
        out = [_task(t) for t in tasks]
    rows = [o for o in out if isinstance(o, Row)]
    found = dict(zip(simulators, out[len(rows):])) if limits else {}
    return Study(rows, found, linear_delay_margin(params) if limits else None)


def linear_delay_margin(params: Params) -> float | None:
    """The delay margin [s] of the clamped loop linearised about upright (the reference's exact discretisation,
    :mod:`unicycle_xval.analysis.linearise`): what the bisection's limit is set against. None when that loop is unstable."""
    from ..analysis import closedloop, linear

    A, B = linear.reference(params, "clamped")
    return closedloop.margins(A, B, params.controller, "clamped")["delay_margin_s"]


def _fmt(v: float | None, digits: str = ".3g") -> str:
    return "—" if v is None else format(v, digits)


def plot(study: Study, path: Path) -> None:
    """Overshoot and oscillations in u against the delay, and against the Coulomb friction, per simulator."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(11, 7), constrained_layout=True)
    sims = list(dict.fromkeys(r.simulator for r in study.rows))
    for col, (kind, label, scale) in enumerate((("delay", "IMU delay at 300 Hz [ms]", 1e3),
                                                 ("coulomb", "hub Coulomb friction [N m]", 1.0))):
        for sim in sims:
            rows = [r for r in study.rows if r.simulator == sim and r.kind == kind and r.overshoot_deg is not None]
            x = [r.value * scale for r in rows]
            style = dict(marker="o", label=sim, lw=2.5 if sim == "lagrange" else 1.2,
                         zorder=3 if sim == "lagrange" else 2)
            axes[0, col].plot(x, [r.overshoot_deg for r in rows], **style)
            axes[1, col].plot(x, [r.u_oscillations for r in rows], **style)
        axes[0, col].set(xlabel=label, ylabel="overshoot [deg]")
        axes[1, col].set(xlabel=label, ylabel="oscillations in u [sign changes]")
        for ax in axes[:, col]:
            ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=9)
    fig.suptitle(f"{SCENARIO}: the paper's Section 7.2 hypotheses")
    fig.savefig(path, dpi=110)
    plt.close(fig)


def blocks(study: Study, figure: Path | None) -> list[Block]:
    """The report's section."""
    head = ["simulator", "condition", "overshoot [deg]", "settling [s]", "oscillations in u", "final phi [deg]"]
    rows = []
    for r in study.rows:
        cond = f"delay {r.value * 1e3:g} ms" if r.kind == "delay" else f"Coulomb {r.value:g} N m"
        rows.append([r.simulator, cond, _fmt(r.overshoot_deg), _fmt(r.settling_time_s),
                     "—" if r.u_oscillations is None else str(r.u_oscillations), _fmt(r.final_phi_deg)]
                    if not r.error else [r.simulator, cond, "failed: " + r.error[:80], "", "", ""])
    out: list[Block] = [
        Heading("The paper's Section 7.2 hypotheses"),
        Text(f"{SCENARIO} with the IMU at {IMU_RATE_HZ:g} Hz and a delay, or with hub Coulomb friction (static = "
             "kinetic) and the ideal sensor. Oscillations in u count its sign changes with a 1 % of u_max "
             "hysteresis."),
        Table(head, rows),
    ]
    if study.limits:
        margin = "" if study.margin_s is None else f" The linearised loop's delay margin: {study.margin_s * 1e3:.3g} ms."
        out += [Text("The delay at which the loop loses stability (its oscillation no longer decays), by bisection "
                     f"to {DELAY_TOL_S * 1e3:g} ms:" + margin),
                Table(["simulator", "stability limit [ms]"],
                      [[s, "stable to 200 ms" if v is None else f"{v * 1e3:.3g}"] for s, v in study.limits.items()])]
    if figure:
        out.append(Figure(figure, "Overshoot and oscillations in u against the IMU delay and the hub friction"))
    return out


__all__ = ["Row", "Study", "blocks", "decays", "one_row", "oscillations", "plot", "run", "stability_delay",
           "variant"]
