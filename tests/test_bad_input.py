"""Every kind of bad input gives exit code 2 and one line naming the thing and the reason (no traceback)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from unicycle_xval.cli import main

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "compare.py"


def _toml(section: str, body: str) -> str:
    return f"[{section}]\n{body}\n"


# (id, arguments, files to create {name: text}, expected message). "{tmp}" is the test's folder.
CASES = [
    ("unknown-simulator", ["--simulator", "gazebo"], {}, "--simulator: unknown simulator 'gazebo'"),
    ("unknown-scenario", ["--scenario", "fig99"], {}, "--scenario: unknown scenario 'fig99'"),
    ("unknown-reference", ["--reference", "bullet"], {}, "--reference: unknown reference 'bullet'"),
    ("unknown-option", ["--frobnicate"], {}, "unrecognized arguments: --frobnicate"),
    ("missing-params", ["--params", "{tmp}/none.toml"], {}, "none.toml: parameter file not found"),
    ("unreadable-params", ["--params", "{tmp}"], {}, "cannot read parameter file (IsADirectoryError"),
    ("malformed-toml", ["--params", "{tmp}/p.toml"], {"p.toml": "[plant\nmf = 1"}, "p.toml: malformed TOML"),
    ("unknown-section", ["--params", "{tmp}/p.toml"], {"p.toml": _toml("wheel", "rw = 1")}, "wheel: unknown section"),
    ("unknown-plant-key", ["--params", "{tmp}/p.toml"], {"p.toml": _toml("plant", "mass = 1")},
     "plant.mass: unknown key"),
    ("unknown-controller-key", ["--params", "{tmp}/p.toml"], {"p.toml": _toml("controller", "Ki = 1")},
     "controller.Ki: unknown key"),
    ("string-value", ["--params", "{tmp}/p.toml"], {"p.toml": _toml("plant", 'mf = "15"')},
     "plant.mf: must be a number, got str"),
    ("bool-value", ["--params", "{tmp}/p.toml"], {"p.toml": _toml("controller", "Kp = false")},
     "controller.Kp: must be a number, got bool"),
    ("nan", ["--params", "{tmp}/p.toml"], {"p.toml": _toml("plant", "If = nan")}, "plant.If: must be finite"),
    ("inf", ["--params", "{tmp}/p.toml"], {"p.toml": _toml("controller", "Kp = inf")}, "controller.Kp: must be finite"),
    ("zero-frame-mass", ["--params", "{tmp}/p.toml"], {"p.toml": _toml("plant", "mf = 0")}, "plant.mf: must be > 0"),
    ("negative-wheel-mass", ["--params", "{tmp}/p.toml"], {"p.toml": _toml("plant", "mw = -7")},
     "plant.mw: must be > 0"),
    ("zero-wheel-radius", ["--params", "{tmp}/p.toml"], {"p.toml": _toml("plant", "rw = 0")}, "plant.rw: must be > 0"),
    ("negative-frame-offset", ["--params", "{tmp}/p.toml"], {"p.toml": _toml("plant", "rf = -0.3")},
     "plant.rf: must be > 0"),
    ("zero-frame-inertia", ["--params", "{tmp}/p.toml"], {"p.toml": _toml("plant", "If = 0")},
     "plant.If: must be > 0"),
    ("negative-wheel-inertia", ["--params", "{tmp}/p.toml"], {"p.toml": _toml("plant", "Iw = -1")},
     "plant.Iw: must be > 0"),
    ("impossible-wheel-inertia", ["--params", "{tmp}/p.toml"], {"p.toml": _toml("plant", "Iw = 0.5")},
     "plant.Iw: 0.5 kg m^2 exceeds mw*rw^2 = 0.288463 kg m^2"),
    ("negative-frame-friction", ["--params", "{tmp}/p.toml"], {"p.toml": _toml("plant", "mu_phi = -3.5")},
     "plant.mu_phi: must be >= 0"),
    ("negative-wheel-friction", ["--params", "{tmp}/p.toml"], {"p.toml": _toml("plant", "mu_theta = -0.1")},
     "plant.mu_theta: must be >= 0"),
    ("negative-gravity", ["--params", "{tmp}/p.toml"], {"p.toml": _toml("plant", "g = -9.81")},
     "plant.g: must be >= 0"),
    ("zero-rate", ["--params", "{tmp}/p.toml"], {"p.toml": _toml("controller", "rate_hz = 0")},
     "controller.rate_hz: must be > 0"),
    ("negative-saturation", ["--params", "{tmp}/p.toml"], {"p.toml": _toml("controller", "u_max = -100")},
     "controller.u_max: must be > 0"),
    ("zero-torque-scale", ["--params", "{tmp}/p.toml"], {"p.toml": _toml("controller", "tau_full_scale = 0")},
     "controller.tau_full_scale: must be > 0"),
    ("negative-derivative-time", ["--params", "{tmp}/p.toml"], {"p.toml": _toml("controller", "Td = -0.1")},
     "controller.Td: must be >= 0"),
    ("zero-duration", ["--duration", "0"], {}, "--duration: must be a finite number of seconds > 0"),
    ("negative-duration", ["--duration", "-5"], {}, "--duration: must be a finite number of seconds > 0"),
    ("nan-duration", ["--duration", "nan"], {}, "--duration: must be a finite number of seconds > 0"),
    ("text-duration", ["--duration", "long"], {}, "argument --duration: invalid float value: 'long'"),
    ("fractional-duration", ["--duration", "0.0005"], {}, "not a whole number of control intervals at 1000.0 Hz"),
    ("rate-vs-duration", ["--params", "{tmp}/p.toml"], {"p.toml": _toml("controller", "rate_hz = 7.5")},
     "duration 5.0 s is not a whole number of control intervals at 7.5 Hz"),
    ("rate-vs-engine-step", ["--simulator", "mujoco", "--params", "{tmp}/p.toml"],
     {"p.toml": _toml("controller", "rate_hz = 3000")}, "--simulator mujoco: timestep: "),
    ("simulator-params-syntax", ["--simulator-params", "paper"], {}, "--simulator-params: expected NAME=FILE.toml"),
    ("simulator-params-unknown", ["--simulator-params", "gazebo={tmp}/p.toml"], {"p.toml": ""},
     "--simulator: unknown simulator 'gazebo'"),
    ("simulator-params-not-run", ["--simulator", "paper", "--simulator-params", "mujoco={tmp}/p.toml"],
     {"p.toml": ""}, "--simulator-params: 'mujoco' is not among the simulators being run"),
    ("simulator-params-bad-file", ["--simulator", "paper", "--simulator-params", "paper={tmp}/p.toml"],
     {"p.toml": _toml("plant", "mf = -1")}, "p.toml: plant.mf: must be > 0"),
    ("missing-tolerances", ["--tolerances", "{tmp}/t.toml"], {}, "t.toml: cannot read tolerance file"),
    ("malformed-tolerances", ["--tolerances", "{tmp}/t.toml"], {"t.toml": "[simulator"},
     "t.toml: malformed TOML"),
    ("negative-tolerance", ["--tolerances", "{tmp}/t.toml"],
     {"t.toml": '[simulator.paper]\nmax_abs_phi_err_deg = -1\nreason = "r"\n'},
     "simulator.paper.max_abs_phi_err_deg: must be a finite number > 0"),
    ("tolerance-missing-for-simulator", ["--simulator", "mujoco", "--tolerances", "{tmp}/t.toml"],
     {"t.toml": '[simulator.lagrange]\nmax_abs_phi_err_deg = 1\nreason = "r"\n'},
     "no tolerance for simulator 'mujoco'"),
    ("unwritable-out", ["--simulator", "paper", "--scenario", "small-angle-5deg", "--duration", "0.01",
                        "--out", "{tmp}/p.toml/rep"], {"p.toml": ""}, "--out {tmp}/p.toml/rep: cannot create"),
]


@pytest.mark.parametrize("args, files, message", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_input_is_one_clear_line_and_exit_2(tmp_path, capsys, args, files, message):
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    argv = [a.replace("{tmp}", str(tmp_path)) for a in args]
    if "--out" not in argv:
        argv += ["--out", str(tmp_path / "rep")]
    assert main(argv + ["--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("compare.py: error: "), err
    assert message.replace("{tmp}", str(tmp_path)) in err, err
    assert not (tmp_path / "rep").exists()


def test_at_least_thirty_cases():
    assert len(CASES) >= 30


def test_from_the_shell_there_is_no_traceback(tmp_path):
    (tmp_path / "p.toml").write_text("[plant]\nmf = nan\n")
    proc = subprocess.run([sys.executable, str(SCRIPT), "--params", str(tmp_path / "p.toml")], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 2 and proc.stderr == f"compare.py: error: {tmp_path / 'p.toml'}: plant.mf: must be finite, got nan\n"
