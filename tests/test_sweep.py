"""Sweeps: grids and samples, and bit-identical rows on every executor (serial, process pool, Dask)."""

from __future__ import annotations

import math
import subprocess
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import pytest

from unicycle_xval.core.params import DEFAULT, ParameterError
from unicycle_xval.studies.sweep import SweepConfig, grid, random_sample, run_sweep

CONFIG = SweepConfig(("paper", "mujoco"), duration_s=0.4, params=DEFAULT)
POINTS = grid([-50.0, 10.0, 35.0], Kp=[150.0, 800.0])
SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "sweep.py"


def _same(a, b):
    # NaN != NaN, so compare the rows' reprs: bit-identical floats print identically
    return [repr(sorted(r.items())) for r in a] == [repr(sorted(r.items())) for r in b]


def test_grid_and_sample_shapes():
    assert len(POINTS) == 6 and POINTS[1].overrides == (("controller.Kp", 800.0),)
    assert POINTS[1].params(DEFAULT).controller.Kp == 800.0 and POINTS[4].phi0_rad == pytest.approx(math.radians(35))
    sample = random_sample(50, seed=3, phi0_deg=(-30, 30), mf=(10, 20))
    assert len(sample) == 50 and all(10 <= dict(p.overrides)["plant.mf"] <= 20 for p in sample)
    assert random_sample(5, seed=3, phi0_deg=(0, 1)) == random_sample(5, seed=3, phi0_deg=(0, 1))
    with pytest.raises(ParameterError, match="sweep axis 'gain'"):
        grid([0.0], gain=[1.0])


@pytest.fixture(scope="module")
def serial_rows():
    return run_sweep(CONFIG, POINTS)


def test_rows_hold_errors_and_the_stabilised_region(serial_rows):
    assert [r["index"] for r in serial_rows] == list(range(6))
    by = {(round(r["phi0_deg"]), r["controller.Kp"]): r for r in serial_rows}
    assert by[(10, 800.0)]["lagrange.stabilised"] and by[(10, 800.0)]["mujoco.max_abs_phi_err_deg"] < 1e-3
    assert not by[(-50, 150.0)]["lagrange.stabilised"]  # a weak gain cannot lift the frame from 50 deg


def test_process_pool_gives_identical_rows(serial_rows):
    with ProcessPoolExecutor(max_workers=2) as pool:
        assert _same(run_sweep(CONFIG, POINTS, executor=pool), serial_rows)


def _distributed():
    """Dask distributed: a declared test dependency, so required under CI; elsewhere a stated skip."""
    from conftest import require

    return require("distributed", why="the Dask executor of the sweeps")


def test_a_real_dask_cluster_of_separate_processes_gives_identical_rows(serial_rows, tmp_path):
    """`dask scheduler` and a `dask worker` process started as a user would (docs/analyses.md, "Sweeps"), then
    `sweep.py --executor dask --scheduler tcp://...`: the rows equal the serial ones (run in this process)."""
    from unicycle_xval.cli.sweep import main

    import json
    import os
    import time

    _distributed()
    file = tmp_path / "scheduler.json"
    dask = [sys.executable, "-m", "distributed.cli.dask_scheduler"]
    worker = [sys.executable, "-m", "distributed.cli.dask_worker"]
    env = {**os.environ, "DASK_DISTRIBUTED__WORKER__DAEMON": "False"}
    procs = [subprocess.Popen([*dask, "--scheduler-file", str(file), "--port", "0", "--no-dashboard"], env=env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        deadline = time.monotonic() + 60
        while not file.exists() and time.monotonic() < deadline:
            time.sleep(0.2)
        address = json.loads(file.read_text())["address"]
        procs += [subprocess.Popen([*worker, "--scheduler-file", str(file), "--nthreads", "1", "--no-dashboard"],
                                   env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
        out = tmp_path / "sweep"
        proc = subprocess.run([sys.executable, str(SCRIPT), "--simulator", "paper", "--simulator", "mujoco",
                               "--phi0-deg=-50:35:3", "--axis", "Kp=150:800:2", "--duration", "0.4", "--executor",
                               "dask", "--scheduler", address, "--out", str(out)], capture_output=True, text=True,
                              timeout=300)
        assert proc.returncode == 0, proc.stderr
        cluster_csv = (out / "sweep.csv").read_text()
    finally:
        for p in procs:
            p.terminate()
        for p in procs:
            p.wait(timeout=30)
    serial = tmp_path / "serial"
    assert main(["--simulator", "paper", "--simulator", "mujoco", "--phi0-deg=-50:35:3", "--axis", "Kp=150:800:2",
                 "--duration", "0.4", "--executor", "serial", "--out", str(serial)]) == 0
    assert cluster_csv == (serial / "sweep.csv").read_text()
    assert len(cluster_csv.splitlines()) == 7


def test_sweep_script_writes_table_and_heatmap(tmp_path):
    proc = subprocess.run([sys.executable, str(SCRIPT), "--simulator", "paper", "--phi0-deg=-20:20:3",
                           "--axis", "Kp=400:800:2", "--duration", "0.2", "--executor", "serial",
                           "--out", str(tmp_path)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    lines = (tmp_path / "sweep.csv").read_text().splitlines()
    assert len(lines) == 7 and lines[0].startswith("index,phi0_deg,controller.Kp")
    assert (tmp_path / "heatmap.png").stat().st_size > 10_000


def test_sweep_bad_input(tmp_path):
    """The script itself, in a process of its own: a bad value inside the grid is one line on stderr, exit 2
    (the other bad inputs in process, below)."""
    proc = subprocess.run([sys.executable, str(SCRIPT), "--axis", "Iw=0.1:0.35:2", "--axis", "mw=5:9:2", "--out",
                           str(tmp_path / "o")], capture_output=True, text=True, timeout=60)
    message = "plant.Iw: 0.35 kg m^2 exceeds mw*rw^2"
    assert proc.returncode == 2 and message in proc.stderr and proc.stderr.count("\n") == 1, proc.stderr


def test_a_row_does_not_depend_on_the_points_before_it():
    """Every run is on a plant built for it: two pitches and two torque ranges (a model parameter) give the same rows
    in one worker, point after point, as each point alone (an engine may keep solver state across resets: Drake's
    contact plant did in the comparison's estimate runs)."""
    config = SweepConfig(("mujoco", "drake-contact"), scenario="fig8-closed-loop-motor", duration_s=0.3,
                         params=DEFAULT)
    points = grid([30.0, 10.0], tau_full_scale=[30.0, 60.0])
    together = run_sweep(config, points)
    alone = [row for p in points for row in run_sweep(config, [p])]
    assert _same(together, alone)
    assert together[1]["mujoco.max_abs_phi_err_deg"] < 1e-4


@pytest.mark.parametrize("args, message", [
    (["--axis", "gain=1:2:3"], "sweep axis 'gain'"),
    (["--axis", "Kp=1:2"], "--axis Kp: expected START:STOP:COUNT"),
    (["--phi0-deg=0:1:0"], "--phi0-deg: COUNT must be >= 1"),
    (["--axis", "plant.mf=-5:5:3"], "plant.mf: must be > 0"),
    (["--simulator", "gazebo"], "unknown simulator 'gazebo'"),
    (["--workers", "0"], "--workers: must be >= 1"),
    (["--duration", "inf"], "--duration: must be a finite number of seconds > 0"),
    (["--simulator", "mujoco", "--axis", "rate_hz=300:300:1"], "does not divide the control interval"),
    (["--axis", "Kp"], "--axis: expected KEY=START:STOP:COUNT, got 'Kp'"),
    (["--random", "0"], "--random: must be >= 1, got 0"),
    (["--scenario", "fig99"], "--scenario: unknown scenario 'fig99'"),
])
def test_sweep_bad_input_in_process(tmp_path, capsys, args, message):
    from unicycle_xval.cli.sweep import main

    assert main([*args, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


@pytest.mark.parametrize("executor", ["process", "dask"])
def test_a_random_sample_on_each_executor_equals_the_serial_one(tmp_path, capsys, executor):
    """The command line's own executors (a local process pool; a local Dask cluster, the one a library user makes
    too: LocalCluster of processes, Client.get_executor()) and --random."""
    from unicycle_xval.cli.sweep import main

    if executor == "dask":
        _distributed()
    common = ["--simulator", "paper", "--phi0-deg=-20:20:3", "--axis", "Kp=400:900:2", "--random", "4", "--seed", "5",
              "--duration", "0.1", "--workers", "2"]
    assert main([*common, "--executor", "serial", "--out", str(tmp_path / "serial")]) == 0
    assert main([*common, "--executor", executor, "--out", str(tmp_path / executor)]) == 0
    assert (tmp_path / executor / "sweep.csv").read_text() == (tmp_path / "serial" / "sweep.csv").read_text()
    assert len((tmp_path / "serial" / "sweep.csv").read_text().splitlines()) == 5
    capsys.readouterr()


def test_the_default_gain_axis_is_the_unicycles_own(tmp_path, capsys):
    """Without --axis the sweep spans half to twice the Kp in use (Table 3's 400:1600 on Table 3), so that it means
    the same on any unicycle."""
    from unicycle_xval.cli.sweep import main

    params = tmp_path / "p.toml"
    params.write_text("[controller]\nKp = 100.0\n")
    assert main(["--simulator", "paper", "--phi0-deg=5:5:1", "--params", str(params), "--duration", "0.05",
                 "--executor", "serial", "--out", str(tmp_path / "s")]) == 0
    lines = (tmp_path / "s" / "sweep.csv").read_text().splitlines()
    header = lines[0].split(",")
    kps = [float(line.split(",")[header.index("controller.Kp")]) for line in lines[1:]]
    assert kps == pytest.approx([50.0, 87.5, 125.0, 162.5, 200.0])
    capsys.readouterr()
