"""The Section 7.2 study (unicycle_xval.studies.study): its counting and stability rules on hand-made series, the delay at
which the reference's loop loses stability against the linearisation's delay margin (an independent computation),
and the section it writes."""

from __future__ import annotations

import numpy as np
import pytest

from unicycle_xval.studies import study
from unicycle_xval.core.params import DEFAULT
from unicycle_xval.core.trajectory import Trajectory


def test_oscillations_count_sign_changes_beyond_the_hysteresis_band():
    assert study.oscillations(np.array([0.0, 5.0, -5.0, 5.0]), 1.0) == 2
    assert study.oscillations(np.array([5.0, 0.5, -0.5, 0.9, -0.9, 5.0]), 1.0) == 0  # chatter within the band
    assert study.oscillations(np.array([5.0, 0.0, -2.0, 0.0, 2.0]), 1.0) == 2  # through zero counts once each way
    assert study.oscillations(np.array([-100.0, -100.0, 3.0]), 1.0) == 1
    assert study.oscillations(np.zeros(10), 1.0) == 0


def _traj(phi: np.ndarray) -> Trajectory:
    n = len(phi)
    state = np.column_stack([np.zeros(n), phi, np.zeros(n), np.zeros(n)])
    return Trajectory(np.arange(n) * 1e-3, state, np.zeros(n), np.zeros(n), np.zeros(n))


def test_decays_tells_a_decaying_oscillation_from_a_limit_cycle_and_a_fall():
    t = np.linspace(0.0, 5.0, 5001)
    assert study.decays(_traj(0.5 * np.exp(-t) * np.cos(20 * t)))
    assert not study.decays(_traj(0.5 * np.cos(20 * t)))  # constant amplitude: not stable
    assert not study.decays(_traj(0.1 + t))  # past horizontal
    assert study.decays(_traj(np.where(t < 1.0, 0.5, 0.0)))  # settled exactly


def test_the_reference_loses_stability_near_the_linearised_delay_margin():
    """The bisection on simulated runs (nonlinear, saturating, 300 Hz IMU) and the delay margin of the linearised
    discrete loop are computed independently; they agree to within the IMU's sample (3.3 ms) and the margin's
    first-order view of a delay that is not a whole number of samples."""
    margin = study.linear_delay_margin(DEFAULT)
    assert margin == pytest.approx(0.0647, abs=5e-4)
    limit = study.stability_delay("lagrange", DEFAULT, hi=0.12, tol=2e-3)
    assert limit is not None and abs(limit - margin) < 1.0 / study.IMU_RATE_HZ + 2e-3, (limit, margin)


def test_the_study_section_holds_the_rows_the_limits_and_the_margin(tmp_path):
    s = study.run(["lagrange"], DEFAULT, delays_s=(0.0, 0.005), coulombs_Nm=(0.0, 3.0), limits=False,
                  duration_s=2.0)
    rows = {(r.kind, r.value): r for r in s.rows}
    assert set(rows) == {("delay", 0.0), ("delay", 0.005), ("coulomb", 0.0), ("coulomb", 3.0)}
    assert rows[("coulomb", 3.0)].overshoot_deg < rows[("coulomb", 0.0)].overshoot_deg  # friction stops it short
    assert rows[("delay", 0.0)].u_oscillations > rows[("coulomb", 0.0)].u_oscillations  # the 300 Hz kicks u
    data = s.to_json()
    assert data["linear_delay_margin_s"] is None and len(data["rows"]) == 4
    text = "\n".join(str(b) for b in s.blocks(tmp_path))
    assert "lagrange" in text and (tmp_path / "open-questions.png").is_file()
