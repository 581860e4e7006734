#!/usr/bin/env python3
"""Every engine's log identified by every engine: does each recover the hidden truth within its interval?

For each simulator a synthetic log (``scripts/synthetic_log.py``'s kind: the motor-actuated Fig. 8 on a frame with
If = 0.5 kg m^2 and mu_phi = 3.0 N m s/rad, IMU and encoder noise 1e-3 rad) is fitted by every simulator and the
published model, from Table 1's values. Prints one line per (log, fit) and the counts: intervals that contain
the truth, and those that do once the log's own engine's step part (its fit of its own log) is counted too.

    python scripts/identify_matrix.py --duration 0.5 --seed 31      # ~25 min on 2 cores
"""

import argparse
import dataclasses
import sys

try:
    from unicycle_xval.core.params import DEFAULT
    from unicycle_xval.core.scenarios import SCENARIOS
    from unicycle_xval.core.simulators import available, with_tag
    from unicycle_xval.studies.identify.fit import fit_scipy
    from unicycle_xval.studies.identify.problem import problem_for
    from unicycle_xval.studies.identify.synthetic import Sensors, synthetic_log
except ModuleNotFoundError as exc:  # run from a clone without installing
    sys.exit(f"identify_matrix.py: error: {exc}; install the project first: python -m pip install -e .")

TRUTH = {"If": 0.5, "mu_phi": 3.0}


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--duration", type=float, default=0.5)
    p.add_argument("--seed", type=int, default=31)
    a = p.parse_args()
    sims = [s for s in with_tag("consistent") if available(s) is None]
    truth = DEFAULT.replace(plant=TRUTH)
    scenario = dataclasses.replace(SCENARIOS["fig8-closed-loop-motor"], duration_s=a.duration)
    found = {}
    for gen in sims:
        log = synthetic_log(gen, truth, scenario, Sensors(seed=a.seed))
        for sim in sims + ["paper"]:
            with problem_for(sim, DEFAULT, log, list(TRUTH), actuation="motor", clamped=False) as problem:
                fit = fit_scipy(problem)
            found[gen, sim] = fit
            print(f"{gen:15s} -> {sim:15s} " + "  ".join(
                f"{e.name} {e.value:.5f} ± {e.half_width:.5f} (step {e.step_bias:+.5f}) "
                f"{'covers' if e.covers(TRUTH[e.name]) else 'MISSES'}" for e in fit.estimates)
                + ("" if fit.explained else "  residual not explained"), flush=True)
    pairs = [(g, s) for g, s in found if s != "paper"]
    total = sum(len(found[k].estimates) for k in pairs)
    raw = sum(e.covers(TRUTH[e.name]) for k in pairs for e in found[k].estimates)
    counted = sum(abs(e.value - TRUTH[e.name]) <= e.engine_half_width + abs(found[k[0], k[0]].estimate(e.name)
                                                                              .step_bias)
                  for k in pairs for e in found[k].estimates)
    paper = sum(not found[g, "paper"].estimate("If").covers(TRUTH["If"]) for g in sims)
    print(f"consistent engines: {raw}/{total} intervals contain the truth; {counted}/{total} with the log's own "
          f"engine's step part counted; the published model misses If on {paper}/{len(sims)} logs")
    return 0


if __name__ == "__main__":
    sys.exit(main())
