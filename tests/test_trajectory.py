"""The trajectory type: exact CSV header, lossless CSV and NPZ round trips."""

from __future__ import annotations

import numpy as np
import pytest

from unicycle_xval.core.trajectory import CSV_HEADER, Trajectory


def test_csv_header_is_the_contract(run, tmp_path):
    path = tmp_path / "t.csv"
    run("lagrange", "fig8-closed-loop").write_csv(path)
    lines = path.read_text().splitlines()
    assert lines[0] == "t,theta,phi,theta_dot,phi_dot,x,u,tau" == CSV_HEADER
    assert len(lines) == 1 + 5001


def test_csv_and_npz_round_trip_bit_for_bit(run, tmp_path):
    traj = run("paper", "fig8-closed-loop-motor")
    traj.write_csv(tmp_path / "t.csv")
    back = Trajectory.read_csv(tmp_path / "t.csv", scenario=traj.scenario, simulator=traj.simulator)
    for name in ("t", "state", "x", "u", "tau"):
        np.testing.assert_array_equal(getattr(back, name), getattr(traj, name))
    diag = Trajectory(traj.t, traj.state, traj.x, traj.u, traj.tau, "s", "sim",
                      diagnostics={"slip_m": np.linspace(0, 1e-7, len(traj))})
    diag.write_npz(tmp_path / "t.npz")
    again = Trajectory.read_npz(tmp_path / "t.npz")
    assert again.equals(diag) and again.scenario == "s" and again.simulator == "sim"
    assert not again.equals(traj)


def test_shapes_are_checked():
    t = np.arange(3.0)
    with pytest.raises(ValueError, match="state has shape"):
        Trajectory(t, np.zeros((3, 3)), t, t, t)
    with pytest.raises(ValueError, match="diagnostic slip_m"):
        Trajectory(t, np.zeros((3, 4)), t, t, t, diagnostics={"slip_m": np.zeros(2)})


def test_reading_a_csv_with_another_header_fails(tmp_path):
    (tmp_path / "x.csv").write_text("time,phi\n0,0\n")
    with pytest.raises(ValueError, match="header"):
        Trajectory.read_csv(tmp_path / "x.csv")
