#!/usr/bin/env python3
"""Benchmarks (not tests): every figure a ratio of two timings taken side by side in this one run.

1. Harness overhead per engine: a closed-loop scenario through the plant contract and the PD loop, against a
   bare loop that steps the same engine the same number of times with the same settings (target <= 1.10x).
2. The analytic reference against MuJoCo on the same scenario (target <= 0.5x), with its accuracy.
3. The whole default comparison (simulate, judge, diagnose, plot, write) against the sum of its simulators'
   own run times (target <= 1.3x).
4. The default comparison on worker processes (``--jobs``) against the same in one process (target <= 0.65 on
   2 cores).
5. Sweep throughput, serial against a process pool on every core (target: parallel efficiency >= 80 %).
6. The default run's time accounted for (its ``timings.json``: the references, the pairs' runs, error estimates,
   judging and diagnosis summed over the workers, the claims, the report), against its physical floor, the
   simulators' own runs divided over the workers (target <= 1.25x), and against the runs with their
   error-estimate twins (the engine work the derived bars need). ``--only split`` runs just this one.
7. The cost of one interval's Jacobian along the trajectory, each engine's own route against the plant contract's
   central differences of the same model, side by side at the same states (MuJoCo's mjd_transitionFD, Drake's
   AutoDiffXd; Pinocchio's continuous derivatives against the analytic model's). ``--only jacobians``.
8. ``unicycle-xval ablation`` on ``--workers`` (target <= 120 s on 2 cores), against its own floor: the engine
   runs and error-estimate twins of the pairs it runs, divided over the workers. ``--only ablation``.

Figures 1 and 2 are medians of ``--repeats`` runs, A and B interleaved so that machine noise hits both alike;
figure 3 is the median of ``--repeats // 2`` whole runs; figure 4 times one parallel and one serial sweep.
Prints a table and writes ``--out`` (JSON).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from unicycle_xval.judge.compare import compare
from unicycle_xval.core.loop import simulate
from unicycle_xval.report.outputs import write_outputs
from unicycle_xval.core.params import DEFAULT
from unicycle_xval.report.provenance import package_versions
from unicycle_xval.core.scenarios import SCENARIOS
from unicycle_xval.core.simulators import SIMULATORS, make_plant, with_tag
from unicycle_xval.studies.sweep import SweepConfig, grid, run_sweep

SCENARIO = SCENARIOS["fig8-closed-loop-motor"]


#: The simulators whose harness overhead is measured: every consistent one (each adapter's ``bare_run`` is the
#: bare engine loop: the engine calls one control interval needs, and nothing of ours).
BENCHED = with_tag("consistent")


def _timed(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def _interleaved(repeats: int, best: bool = False, **fns) -> dict[str, float]:
    """Median time of each function, run in turn ``repeats`` times (``best``: also ``"<name>_best"``, the
    fastest of them: on a shared machine noise only ever adds time, so the fastest of interleaved repeats is the
    least disturbed measure of each, as Python's timeit documentation advises)."""
    times: dict[str, list[float]] = {k: [] for k in fns}
    for _ in range(repeats):
        for k, fn in fns.items():
            times[k].append(_timed(fn))
    out = {k: statistics.median(v) for k, v in times.items()}
    if best:
        out.update({f"{k}_best": min(v) for k, v in times.items()})
    return out


def harness_overhead(repeats: int) -> dict[str, dict[str, float]]:
    n = SCENARIO.samples(DEFAULT.controller.rate_hz)
    out = {}
    for name in BENCHED:
        plant = make_plant(name, DEFAULT)
        taus = simulate(plant, SCENARIO, DEFAULT).tau[:n]  # the bare loop replays the run's own torques

        def harness():
            simulate(plant, SCENARIO, DEFAULT)

        def engine():
            plant.reset(SCENARIO.initial_state, clamped=False, actuation="motor")
            plant.bare_run(n, taus)

        t = _interleaved(repeats, best=True, harness=harness, bare=engine)
        plant.close()
        out[name] = {"harness_s": t["harness"], "bare_s": t["bare"], "ratio": t["harness"] / t["bare"],
                     "best_ratio": t["harness_best"] / t["bare_best"]}
    return out


def reference_vs_mujoco(repeats: int) -> dict[str, float]:
    lagrange, mujoco = make_plant("lagrange", DEFAULT), make_plant("mujoco", DEFAULT)
    t = _interleaved(repeats, lagrange=lambda: simulate(lagrange, SCENARIO, DEFAULT),
                     mujoco=lambda: simulate(mujoco, SCENARIO, DEFAULT))
    tight = simulate(make_plant("lagrange", DEFAULT, timestep=DEFAULT.controller.dt / 64), SCENARIO, DEFAULT)
    err = float(np.max(np.abs(simulate(lagrange, SCENARIO, DEFAULT).state[:, :2] - tight.state[:, :2])))
    return {"lagrange_s": t["lagrange"], "mujoco_s": t["mujoco"], "ratio": t["lagrange"] / t["mujoco"],
            "lagrange_error_rad": err}


def compare_overhead(repeats: int) -> dict[str, float]:
    runs = []
    for _ in range(repeats):
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            comparison = compare(list(SCENARIOS), list(SIMULATORS), params=DEFAULT)
            write_outputs(comparison, Path(tmp) / "rep")
            total = time.perf_counter() - t0
        # the simulators' own time: every pair's run, and each scenario's reference run
        sims = sum(r.run_time_s for r in comparison.results)
        ref_runs = [_timed(lambda sc=sc: simulate(make_plant("lagrange", DEFAULT), SCENARIOS[sc], DEFAULT))
                    for sc in SCENARIOS]
        runs.append((total, sims + sum(ref_runs)))
    total, sims = statistics.median(r[0] for r in runs), statistics.median(r[1] for r in runs)
    return {"whole_run_s": total, "simulators_s": sims, "ratio": total / sims}


def parallel_run(jobs: int) -> dict[str, float]:
    """The default comparison on ``jobs`` worker processes against the same comparison in one process, taken one
    after the other (the outputs are the same bit for bit: tests/test_parallel.py)."""
    times = {}
    for n in (1, jobs):
        t0 = time.perf_counter()
        compare(list(SCENARIOS), list(SIMULATORS), params=DEFAULT, jobs=n)
        times[n] = time.perf_counter() - t0
    return {"jobs": jobs, "serial_s": times[1], "parallel_s": times[jobs], "ratio": times[jobs] / times[1]}


def default_run_split(jobs: int) -> dict[str, Any]:
    """The default run (``unicycle-xval compare --no-video``, on ``jobs`` workers) timed whole, and its
    ``timings.json``: where the wall time went, and the physical floor, the simulators' own runs (every pair's
    and every reference's) divided over the workers, against which the whole run is set."""
    from unicycle_xval.cli import main as cli

    import contextlib
    import io

    with tempfile.TemporaryDirectory() as tmp, contextlib.redirect_stdout(io.StringIO()):  # not the matrix
        t0 = time.perf_counter()
        cli(["compare", "--out", str(Path(tmp) / "rep"), "--jobs", str(jobs), "--no-video", "--quiet"])
        total = time.perf_counter() - t0
        timing = json.loads((Path(tmp) / "rep" / "timings.json").read_text())
    runs = timing["workers"]["run_s"] + sum(r["run_s"] for r in timing["references"])
    estimates = timing["workers"]["estimate_s"] + sum(r["estimate_s"] for r in timing["references"])
    floor = runs / max(1, jobs)
    # The derived bars need every pair's error-estimate twin: the engine work of a judged run is both.
    judged = (runs + estimates) / max(1, jobs)
    return {"jobs": jobs, "whole_run_s": total, "floor_s": floor, "ratio": total / floor,
            "floor_with_estimates_s": judged, "ratio_with_estimates": total / judged,
            "wall": timing["wall"], "workers": timing["workers"], "sections": timing["sections"]}


def ablation_time(jobs: int) -> dict[str, Any]:
    """The ablation as ``unicycle-xval ablation`` runs it (every available simulator with hidden defaults, the
    ideal-plant scenarios, Table 1), timed whole, with the work it did (:attr:`Ablation.work`)."""
    from unicycle_xval.core.simulators import available
    from unicycle_xval.studies import ablation

    names = [n for n in SIMULATORS if available(n) is None and ablation.hidden_defaults(n)]
    t0 = time.perf_counter()
    result = ablation.run(names, DEFAULT, jobs=jobs)
    total = time.perf_counter() - t0
    work = result.work
    floor = (work.get("run_s", 0.0) + work.get("estimate_s", 0.0)) / max(1, jobs)  # (a failed pair has no timing)
    return {"jobs": jobs, "whole_run_s": total, "rows": len(result.rows), "floor_with_estimates_s": floor,
            "ratio_with_estimates": total / floor if floor > 0 else float("nan"), "work": work}


def _print_ablation(r: dict[str, Any]) -> None:
    w = r["work"]
    print(f"\nablation on {r['jobs']} workers: {r['whole_run_s']:.1f} s (target <= 120 s on 2 cores), "
          f"{r['ratio_with_estimates']:.2f}x its runs with their error-estimate twins over the workers "
          f"({r['floor_with_estimates_s']:.1f} s); {r['rows']} rows, {w['rows_not_run_again']:.0f} not run again "
          f"(a default that changes nothing there), {w['pairs_run']:.0f} pairs run")
    for k in ("run_s", "estimate_s", "judge_s", "diagnosis_s"):
        print(f"  pairs  {k:24s} {w.get(k, 0.0):7.2f} s  (summed over the workers)")


def sweep_scaling(points: int, workers: int) -> dict[str, float]:
    config = SweepConfig(("mujoco",), duration_s=1.0, params=DEFAULT)
    pts = grid(list(np.linspace(-30, 30, points // 4)), Kp=[400.0, 800.0, 1200.0, 1600.0])
    with ProcessPoolExecutor(max_workers=workers) as pool:
        run_sweep(config, pts[:workers], executor=pool)  # start the workers and import the engines first
        t_par = _timed(lambda: run_sweep(config, pts, executor=pool))
    t_ser = _timed(lambda: run_sweep(config, pts))
    speedup = t_ser / t_par
    return {"points": len(pts), "workers": workers, "serial_runs_per_s": len(pts) / t_ser,
            "parallel_runs_per_s": len(pts) / t_par, "speedup": speedup, "efficiency": speedup / workers}


def main() -> int:
    p = argparse.ArgumentParser(prog="bench.py", description=__doc__.split("\n\n")[0])
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--sweep-points", type=int, default=80)
    p.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    p.add_argument("--out", default="reports/bench.json")
    p.add_argument("--only", choices=("split", "jacobians", "harness", "ablation"),
                   help="split: only the default run's time accounted for; jacobians: only the Jacobians' cost; "
                   "harness: only the harness overhead; ablation: only the ablation's time")
    args = p.parse_args()
    only = {  # --only NAME: (its key in --out, the benchmark, its printout)
        "split": ("default_run_split", lambda: default_run_split(args.workers), _print_split),
        "jacobians": ("jacobians", jacobian_costs, _print_jacobians),
        "harness": ("harness_overhead", lambda: harness_overhead(args.repeats), _print_harness),
        "ablation": ("ablation", lambda: ablation_time(args.workers), _print_ablation),
    }
    if args.only:
        key, run, show = only[args.only]
        r = run()
        show(r)
        _write(Path(args.out), {key: r, "versions": package_versions()})
        return 0

    results = {"machine": {"cpus": os.cpu_count(), "python": platform.python_version(),
                           "platform": platform.platform()}, "versions": package_versions()}
    print("harness overhead (closed loop through the plant contract / bare engine loop), target <= 1.10x",
          file=sys.stderr)
    results["harness_overhead"] = harness_overhead(args.repeats)
    print("analytic reference / mujoco, target <= 0.5x", file=sys.stderr)
    results["reference_vs_mujoco"] = reference_vs_mujoco(args.repeats)
    print("whole comparison / its simulators, target <= 1.3x", file=sys.stderr)
    results["compare_overhead"] = compare_overhead(max(1, args.repeats // 2))
    print(f"default comparison on {args.workers} worker processes / serial, target <= 0.65 on 2 cores",
          file=sys.stderr)
    results["parallel_compare"] = parallel_run(args.workers)
    print("sweep serial vs process pool, target efficiency >= 80 %", file=sys.stderr)
    results["sweep"] = sweep_scaling(args.sweep_points, args.workers)
    print(f"the default run on {args.workers} workers, its time accounted for", file=sys.stderr)
    results["default_run_split"] = default_run_split(args.workers)
    print("one interval's Jacobian: each engine's own route against the plant contract", file=sys.stderr)
    results["jacobians"] = jacobian_costs()
    print(f"the ablation on {args.workers} workers", file=sys.stderr)
    results["ablation"] = ablation_time(args.workers)

    print(f"\n{'figure':52s} {'ratio':>8s} {'target':>8s}")
    _print_harness(results["harness_overhead"])
    r = results["reference_vs_mujoco"]
    print(f"{'analytic reference / mujoco (fig8-closed-loop-motor)':52s} {r['ratio']:7.3f}x {'<= 0.5':>8s}   "
          f"({r['lagrange_s'] * 1e3:.0f} ms vs {r['mujoco_s'] * 1e3:.0f} ms; error {r['lagrange_error_rad']:.1e} rad)")
    r = results["compare_overhead"]
    print(f"{'whole compare.py run / sum of simulator runs':52s} {r['ratio']:7.3f}x {'<= 1.3':>8s}   "
          f"({r['whole_run_s']:.1f} s vs {r['simulators_s']:.1f} s)")
    r = results["parallel_compare"]
    print(f"{'default compare on ' + str(r['jobs']) + ' workers / in one process':52s} {r['ratio']:7.3f}x "
          f"{'<= 0.65':>8s}   ({r['parallel_s']:.1f} s vs {r['serial_s']:.1f} s)")
    r = results["sweep"]
    print(f"{'sweep parallel efficiency on ' + str(r['workers']) + ' processes':52s} {r['efficiency']:7.1%} "
          f"{'>= 80%':>8s}   ({r['serial_runs_per_s']:.1f} vs {r['parallel_runs_per_s']:.1f} runs/s)")
    _print_split(results["default_run_split"])
    _print_jacobians(results["jacobians"])
    _print_ablation(results["ablation"])
    _write(Path(args.out), results)
    print(f"wrote {args.out}", file=sys.stderr)
    return 0


def _write(out: Path, results: dict[str, Any]) -> None:
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(results, indent=2) + "\n")


def _print_harness(r: dict[str, Any]) -> None:
    for name, h in r.items():
        print(f"{'harness overhead, ' + name:52s} {h['ratio']:7.3f}x {'<= 1.10':>8s}   "
              f"({h['harness_s'] * 1e3:.0f} ms vs {h['bare_s'] * 1e3:.0f} ms; "
              f"fastest of each {h['best_ratio']:.3f}x)")


def jacobian_costs(states: int = 6) -> list[dict[str, Any]]:
    """Each engine route's cost per interval Jacobian beside the plant contract's, at the same states along
    fig8-closed-loop-motor (:mod:`unicycle_xval.analysis.routes`), and its agreement."""
    from unicycle_xval.analysis import routes

    out = []
    for name, call in (("mujoco", lambda: routes.mujoco_transition_along("mujoco", DEFAULT, count=states)),
                       ("drake", lambda: routes.drake_autodiff_along("drake", DEFAULT, count=states)),
                       ("pinocchio", lambda: routes.pinocchio_along(DEFAULT, count=states))):
        try:
            r = call()
        except ImportError as exc:
            out.append({"engine": name, "error": str(exc)})
            continue
        contract = r.get("contract_s_per_jacobian", r.get("reference_s_per_jacobian"))
        out.append({"engine": name, "route": r["route"], "route_s": r["engine_s_per_jacobian"],
                    "baseline_s": contract, "ratio": r["engine_s_per_jacobian"] / contract,
                    "baseline": "plant contract" if "contract_s_per_jacobian" in r else "analytic complex step",
                    "rel_err": r.get("A_rel_err", r.get("rel_err"))})
    return out


def _print_jacobians(rows: list[dict[str, Any]]) -> None:
    print("\none interval's Jacobian along fig8-closed-loop-motor: each engine's own route / its baseline")
    for r in rows:
        if "error" in r:
            print(f"  {r['engine']:10s} not run: {r['error']}")
            continue
        print(f"  {r['engine']:10s} {r['ratio']:6.2f}x  ({r['route_s'] * 1e3:.2f} ms vs {r['baseline_s'] * 1e3:.2f} ms "
              f"{r['baseline']}; agreement {r['rel_err']:.1e})  {r['route']}")


def _print_split(r: dict[str, Any]) -> None:
    print(f"\ndefault run on {r['jobs']} workers: {r['whole_run_s']:.1f} s, {r['ratio']:.2f}x its floor "
          f"({r['floor_s']:.1f} s: the simulators' own runs over the workers; target <= 1.25x), "
          f"{r['ratio_with_estimates']:.2f}x the runs with their error-estimate twins "
          f"({r['floor_with_estimates_s']:.1f} s)")
    for k, v in r["wall"].items():
        print(f"  wall   {k:24s} {v:7.2f} s")
    for k, v in r["workers"].items():
        print(f"  pairs  {k:24s} {v:7.2f} s  (summed over the workers)")
    for k, v in r["sections"].items():
        print(f"  report {k:24s} {v:7.2f} s")


if __name__ == "__main__":
    sys.exit(main())
