"""scripts/compare.py: the file contract and the exit-code contract (docs/judging.md, "Reading the report")."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from unicycle_xval.core.trajectory import CSV_HEADER

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "compare.py"


def compare(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(SCRIPT), *args], capture_output=True, text=True, cwd=cwd,
                          timeout=600)


#: the scenarios of the file-contract test: the free wheel's closed loop under motor actuation, the small angle, the
#: clamped rig (not fig8-closed-loop at full length, whose rider-mass claim adds its own runs:
#: tests/test_claims.py's)
CONTRACT_SCENARIOS = ("fig8-closed-loop-motor", "small-angle-5deg", "fig14-clamped-30deg")


def test_paper_and_lagrange_write_the_file_contract(tmp_path):
    """The files of SPEC section 5 at full length (every simulator on every scenario is the conformance
    matrix's): trajectories with the exact header and N + 1 rows, summary.json's fields and verdicts."""
    out = tmp_path / "rep"
    args = [a for sc in CONTRACT_SCENARIOS for a in ("--scenario", sc)]
    proc = compare("--simulator", "paper", "--simulator", "lagrange", *args, "--no-video", "--out", str(out),
                   "--quiet")
    assert proc.returncode == 0, proc.stderr
    for scenario in CONTRACT_SCENARIOS:
        for sim in ("paper", "lagrange"):
            path = out / "trajectories" / scenario / f"{sim}.csv"
            lines = path.read_text().splitlines()
            assert lines[0] == CSV_HEADER and len(lines) == 5002
    summary = json.loads((out / "summary.json").read_text())
    assert summary["reference"] == "lagrange"
    assert summary["params"]["plant"]["mf"] == 15.0 and "mujoco" in summary["versions"]
    entries = {(r["scenario"], r["simulator"]): r for r in summary["results"]}
    assert set(entries) == {(sc, sim) for sc in CONTRACT_SCENARIOS for sim in ("paper", "lagrange")}
    for (scenario, sim), r in entries.items():
        assert {"max_abs_phi_err_rad", "rms_phi_err_rad", "max_abs_x_err_m"} <= r["metrics"].keys()
        assert r["verdict"] == ("flagged" if sim == "paper" else "agree"), (scenario, sim)
        assert isinstance(r["diagnosis"], str) and (sim == "lagrange" or r["diagnosis"])
    assert entries[("small-angle-5deg", "paper")]["diagnosis_causes"] == ["model"]  # 0.006 deg: a model difference
    assert entries[("fig8-closed-loop-motor", "lagrange")]["metrics"]["max_abs_phi_err_rad"] == 0.0


def test_a_known_discrepancy_not_seen_is_an_error(tmp_path):
    # With a tolerance so loose that the paper model "agrees", the suite has missed what it knows is there.
    tol = tmp_path / "tol.toml"
    tol.write_text('[simulator.paper]\nmax_abs_phi_err_deg = 90\nmax_abs_x_err_m = 1\nreason = "too loose"\n'
                   '[simulator.lagrange]\nmax_abs_phi_err_deg = 1e-6\nmax_abs_x_err_m = 1e-8\nreason = "self"\n'
                   '[[known]]\nsimulators = ["paper"]\nreferences = ["lagrange"]\nscenarios = ["fig7-open-loop"]\n'
                   'explanation = "M22"\n')
    proc = compare("--simulator", "paper", "--scenario", "fig7-open-loop", "--tolerances", str(tol), "--no-video",
                   "--jobs", "1", "--out", str(tmp_path / "rep"), "--quiet")
    assert proc.returncode == 1 and "UNEXPECTED" in proc.stdout


def test_a_five_percent_heavier_frame_in_an_engine_is_caught(tmp_path):
    """A deliberate modelling error: MuJoCo built with mf * 1.05 against the default reference (2 s of Fig. 8, which
    the error dominates from the start)."""
    heavy = tmp_path / "heavy.toml"
    heavy.write_text("[plant]\nmf = 15.75\n")
    proc = compare("--simulator", "mujoco", "--simulator-params", f"mujoco={heavy}", "--scenario", "fig8-closed-loop",
                   "--duration", "2", "--no-video", "--jobs", "1", "--out", str(tmp_path / "rep"), "--quiet")
    assert proc.returncode == 1, proc.stderr
    (result,) = json.loads((tmp_path / "rep" / "summary.json").read_text())["results"]
    assert result["verdict"] == "flagged" and result["expected_verdict"] == "agree"
    assert {t["term"] for t in result["diagnosis_terms"]} == {"M[theta,theta]", "M[theta,phi]", "M[phi,phi]",
                                                             "G[phi]", "C[theta]"}
    assert result["diagnosis_causes"] == ["model"]
    for term in ("M[theta,theta]", "M[theta,phi]", "M[phi,phi]", "G[phi]"):
        assert f"{term} (" in result["diagnosis"], result["diagnosis"]
    summary = json.loads((tmp_path / "rep" / "summary.json").read_text())
    assert summary["simulator_params"]["mujoco"]["plant"]["mf"] == 15.75 and summary["params"]["plant"]["mf"] == 15.0
