"""The unicycles that once broke a run (``examples/regressions/*.toml``, each saying what broke).

A parameter file runs through the command line to a complete report (fig8-closed-loop at full length brings in
every report extra, the rider-mass claim's own runs included); a fuzzer's case (``fuzz-*.toml``, with its
``[fuzz]`` table) is replayed through the fuzzer's properties, which must find nothing."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from unicycle_xval.cli.compare import main
from unicycle_xval.cli.draws import read_case
from unicycle_xval.cli.fuzzcheck import check
from unicycle_xval.core.params import load_params
from unicycle_xval.studies.claims import CLAIMS, rider_masses

FOLDER = Path(__file__).resolve().parents[1] / "examples" / "regressions"
REGRESSIONS = sorted(p for p in FOLDER.glob("*.toml") if not p.name.startswith("fuzz-"))
FUZZ_CASES = sorted(FOLDER.glob("fuzz-*.toml"))


def test_there_are_regression_cases():
    assert REGRESSIONS and FUZZ_CASES


@pytest.mark.parametrize("path", FUZZ_CASES, ids=[p.stem for p in FUZZ_CASES])
def test_a_case_the_fuzzer_found_is_fixed(path, tmp_path):
    checked = check(read_case(path), tmp_path)
    assert not checked.problems, "; ".join(map(str, checked.problems))


def test_a_scenario_whose_variant_is_invalid_on_the_unicycle_is_refused_up_front(tmp_path):
    checked = check(read_case(FOLDER / "fuzz-imu-300hz-slow-controller.toml"), tmp_path)
    assert checked.compare_code == 2 and "--scenario fig13-imu-300hz" in checked.refused
    assert "sensor.rate_hz" in checked.refused and not (tmp_path / "compare").exists()


@pytest.mark.parametrize("path", REGRESSIONS, ids=[p.stem for p in REGRESSIONS])
def test_a_regression_case_gives_a_complete_report(path, tmp_path, capsys):
    out = tmp_path / "rep"
    code = main(["--params", str(path), "--simulator", "lagrange", "--simulator", "paper", "--scenario",
                 "fig8-closed-loop", "--no-video", "--jobs", "1", "--out", str(out), "--quiet"])
    assert code in (0, 1), capsys.readouterr().err
    assert (out / "report.html").is_file() and (out / "report.md").is_file()
    summary = json.loads((out / "summary.json").read_text())
    assert {(r["scenario"], r["simulator"]) for r in summary["results"]} == {
        ("fig8-closed-loop", "lagrange"), ("fig8-closed-loop", "paper")}
    claims = {c["id"]: c for c in summary["paper_claims"]}
    assert set(claims) == set(CLAIMS) and all(c["explanation"] for c in claims.values())
    rider = claims["rider-mass-improves-stability"]  # its own runs, on this unicycle's own scale
    assert rider["verdict"] != "not checkable"
    assert set(rider["values"]) == {f"mf = {m:g} kg" for m in rider_masses(load_params(path).plant.mf)}


def test_a_thin_disk_wheel_is_run_not_refused(tmp_path):
    """The fuzzer's case (a wheel of Table 1's disk ratio on another mass, refused by MuJoCo for an ulp): compare
    now runs it to a complete report."""
    checked = check(read_case(FOLDER / "fuzz-thin-disk-wheel.toml"), tmp_path)
    assert checked.compare_code in (0, 1) and not checked.problems, checked.refused
