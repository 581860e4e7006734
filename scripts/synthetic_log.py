#!/usr/bin/env python3
"""Write a synthetic log with a known truth (``unicycle_xval.studies.identify.synthetic``): one simulator runs a
scenario on a unicycle with the parameters changed by --set, read by sensors with noise and quantisation.
The truth is what --set says; keep it out of the identification's inputs to test it.

    python scripts/synthetic_log.py --set plant.If=0.5 --set plant.mu_phi=3.0 --out examples/logs/fig8-motor-1s.csv
"""

import argparse
import dataclasses
import sys

try:
    from unicycle_xval.core.params import ParameterError, load_params
    from unicycle_xval.core.scenarios import get_scenario
    from unicycle_xval.studies.identify.synthetic import Sensors, synthetic_log, write_log
except ModuleNotFoundError as exc:  # run from a clone without installing
    sys.exit(f"synthetic_log.py: error: {exc}; install the project first: python -m pip install -e .")


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--simulator", default="lagrange")
    p.add_argument("--scenario", default="fig8-closed-loop-motor")
    p.add_argument("--duration", type=float, default=1.0, help="[s] (default 1)")
    p.add_argument("--params", help="the unicycle before --set (default: the paper's Tables)")
    p.add_argument("--set", action="append", default=[], metavar="SECTION.NAME=VALUE", help="the hidden truth")
    p.add_argument("--noise-phi", type=float, default=1e-3, help="IMU noise [rad] (default 1e-3)")
    p.add_argument("--noise-theta", type=float, default=1e-3, help="encoder noise [rad] (default 1e-3)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--input", choices=("tau", "u", "none"), default="tau")
    p.add_argument("--out", required=True, metavar="LOG.csv")
    a = p.parse_args()
    try:
        over: dict = {}
        for item in a.set:
            key, _, value = item.partition("=")
            section, _, name = key.partition(".")
            over.setdefault(section, {})[name] = float(value)
        truth = load_params(a.params).replace(**over)
        scenario = dataclasses.replace(get_scenario(a.scenario), duration_s=a.duration)
    except (ParameterError, KeyError, ValueError) as exc:
        print(f"synthetic_log.py: error: {exc}", file=sys.stderr)
        return 2
    sensors = Sensors(noise={"phi": a.noise_phi, "theta": a.noise_theta}, seed=a.seed)
    log = synthetic_log(a.simulator, truth, scenario, sensors, input_name=a.input)
    write_log(log, a.out)
    print(f"wrote {a.out}: {len(log)} samples", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
