"""Safe outputs: the report folder appears whole or not at all; an interrupted run leaves the old one intact."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from unicycle_xval.report import outputs
from unicycle_xval.judge.compare import compare
from unicycle_xval.report.outputs import OutputError, write_outputs
from unicycle_xval.core.params import DEFAULT

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "compare.py"


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def small_comparison():
    return compare(["small-angle-5deg"], ["paper"], params=DEFAULT)


def test_outputs_are_complete(small_comparison, tmp_path):
    write_outputs(small_comparison, tmp_path / "rep")
    files = set(_snapshot(tmp_path / "rep"))
    assert {"summary.json", "report.md", "report.html", "trajectories/small-angle-5deg/paper.csv",
            "trajectories/small-angle-5deg/lagrange.csv", "figures/small-angle-5deg.png"} <= files
    assert [p.name for p in tmp_path.iterdir()] == ["rep"]


def test_an_interrupted_write_leaves_the_previous_report_intact(small_comparison, tmp_path, monkeypatch):
    out = tmp_path / "rep"
    write_outputs(small_comparison, out)
    before = _snapshot(out)

    def interrupted(comparison, root, **kwargs):
        (root / "report.md").write_text("half a report")
        raise KeyboardInterrupt

    monkeypatch.setattr(outputs, "write_report", interrupted)
    with pytest.raises(KeyboardInterrupt):
        write_outputs(small_comparison, out)
    assert _snapshot(out) == before
    assert [p.name for p in tmp_path.iterdir()] == ["rep"]  # no partial folder left beside it


def test_an_unwritable_output_folder_is_named(small_comparison, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    with pytest.raises(OutputError, match=f"--out {blocker}/rep: cannot create the output folder"):
        write_outputs(small_comparison, blocker / "rep")


def test_a_killed_run_leaves_the_previous_report_intact(tmp_path):
    out = tmp_path / "rep"
    from unicycle_xval.cli.compare import main

    args = ["--simulator", "paper", "--no-video", "--out", str(out)]
    assert main(args + ["--scenario", "small-angle-5deg", "--jobs", "1", "--quiet"]) == 0  # the previous report
    before = _snapshot(out)
    args = [sys.executable, str(SCRIPT), *args]
    proc = subprocess.Popen(args, stderr=subprocess.PIPE, text=True)
    assert "[1/" in proc.stderr.readline()  # the run is under way
    time.sleep(0.5)
    proc.send_signal(signal.SIGTERM)
    proc.communicate(timeout=60)
    assert proc.returncode == 130
    assert _snapshot(out) == before
    assert sorted(os.listdir(tmp_path)) == ["rep"]


def test_out_never_replaces_what_is_not_a_report(small_comparison, tmp_path):
    precious = tmp_path / "thesis"
    precious.mkdir()
    (precious / "thesis.tex").write_text("years of work")
    with pytest.raises(OutputError, match="holds no unicycle-xval report"):
        write_outputs(small_comparison, precious)
    assert (precious / "thesis.tex").read_text() == "years of work"
    notes = tmp_path / "notes.txt"
    notes.write_text("keep")
    with pytest.raises(OutputError, match="is a file, not a folder"):
        write_outputs(small_comparison, notes)
    assert notes.read_text() == "keep"
    (tmp_path / "empty").mkdir()
    write_outputs(small_comparison, tmp_path / "empty")  # an empty folder, or a previous report, is replaced
    write_outputs(small_comparison, tmp_path / "empty")
    assert (tmp_path / "empty" / "summary.json").exists()


def test_the_report_folder_gets_the_ordinary_permissions(small_comparison, tmp_path):
    from unicycle_xval.core.atomic import umask

    write_outputs(small_comparison, tmp_path / "rep")
    assert (tmp_path / "rep").stat().st_mode & 0o777 == 0o777 & ~umask()
    assert (tmp_path / "rep" / "summary.json").stat().st_mode & 0o777 == 0o666 & ~umask()


def test_what_a_killed_run_left_is_tidied_on_the_next(small_comparison, tmp_path):
    out = tmp_path / "rep"
    write_outputs(small_comparison, out)
    before = _snapshot(out)
    # killed between the swap's two renames: the previous report sits in the hidden .old folder, out is gone
    old = tmp_path / ".rep.old-x"
    old.mkdir()
    os.replace(out, old / "rep")
    # and a work folder from a run killed an hour ago
    stale = tmp_path / ".rep.partial-y"
    stale.mkdir()
    (stale / "summary.json").write_text("{}")
    os.utime(stale, (time.time() - 7200, time.time() - 7200))
    from unicycle_xval.report.outputs import _recover

    _recover(out)
    assert _snapshot(out) == before and sorted(os.listdir(tmp_path)) == ["rep"]


def test_a_report_from_before_the_manifest_is_recognised_and_a_look_alike_is_not(small_comparison, tmp_path):
    """A report written before the manifest existed is known by its summary.json and replaced (its own files
    only); a summary.json that is not the suite's, or not JSON at all, is somebody else's folder."""
    legacy = tmp_path / "old"
    write_outputs(small_comparison, legacy)
    (legacy / outputs.MANIFEST).unlink()
    (legacy / "figures" / "stale.png").write_bytes(b"png")
    write_outputs(small_comparison, legacy)
    assert not (legacy / "figures" / "stale.png").exists() and (legacy / outputs.MANIFEST).is_file()
    for text in ('{"reference": "lagrange"}', "not json", "[1, 2]"):
        other = tmp_path / f"other{len(text)}"
        other.mkdir()
        (other / "summary.json").write_text(text)
        with pytest.raises(OutputError, match="holds no unicycle-xval report"):
            write_outputs(small_comparison, other)
        assert (other / "summary.json").read_text() == text


def test_a_failed_swap_puts_the_previous_report_back(small_comparison, tmp_path, monkeypatch):
    out = tmp_path / "rep"
    write_outputs(small_comparison, out)
    before = _snapshot(out)
    real, calls = os.replace, []

    def second_fails(src, dst):
        calls.append(dst)
        if len(calls) == 2:  # the new report into place
            raise OSError(28, "No space left on device")
        return real(src, dst)

    monkeypatch.setattr(outputs.os, "replace", second_fails)
    with pytest.raises(OutputError):
        write_outputs(small_comparison, out)
    monkeypatch.undo()
    assert _snapshot(out) == before and not list(tmp_path.glob(".rep.*"))


def test_timings_json_accounts_for_the_run(tmp_path, capsys):
    """timings.json says where the run's time went: the phases of the main process, the pairs' parts summed over
    the workers (each pair's own parts add up to them), every section and reference."""
    import json

    from unicycle_xval.cli.compare import main

    out = tmp_path / "rep"
    assert main(["--simulator", "paper", "--simulator", "mujoco", "--scenario", "fig7-open-loop", "--duration", "0.2",
                 "--no-video", "--jobs", "1", "--quiet", "--out", str(out)]) in (0, 1)
    t = json.loads((out / "timings.json").read_text())
    assert {"references_wall_s", "pairs_wall_s", "claims_s", "trajectories_s", "report_s", "summary_s"} <= set(t["wall"])
    assert set(t["sections"]) == {"paper_claims", "videos", "paper_figures"} and t["jobs"] == 1
    assert [(p["scenario"], p["simulator"]) for p in t["pairs"]] == [("fig7-open-loop", "paper"),
                                                                      ("fig7-open-loop", "mujoco")]
    for part in ("run_s", "estimate_s", "judge_s", "diagnosis_s"):
        assert t["workers"][part] == sum(p[part] for p in t["pairs"]) and all(p[part] >= 0 for p in t["pairs"])
    for p in t["pairs"]:
        assert p["run_time_s"] == pytest.approx(p["run_s"] + p["estimate_s"])
    assert t["references"][0]["scenario"] == "fig7-open-loop" and t["references"][0]["run_s"] > 0
    assert sum(t["workers"].values()) <= t["wall"]["pairs_wall_s"] * 1.01  # one process: the parts fit its wall
    capsys.readouterr()
