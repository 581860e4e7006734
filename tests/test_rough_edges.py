"""The rough edges a new user hit, each through the public command line (docs/cli.md, "Bad input")."""

from __future__ import annotations

import errno
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from unicycle_xval.cli.compare import main

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "scripts" / "compare.py"


def _run(*args: str) -> subprocess.CompletedProcess:
    """The command line, in one process (``--jobs 1``: no worker to start for these small runs; a test's own
    ``--jobs`` comes after it and wins), without the video and the figures (none of these looks at them)."""
    return subprocess.run([sys.executable, str(SCRIPT), "--jobs", "1", "--no-video", "--no-plots", *args],
                          capture_output=True, text=True, timeout=600)


def test_a_parameter_file_from_a_windows_editor_is_read(tmp_path):
    """A UTF-8 byte-order mark and CRLF line ends are a valid text file: the same run as the plain file."""
    plain, windows = tmp_path / "plain.toml", tmp_path / "windows.toml"
    plain.write_bytes(b"[plant]\nmf = 15.5\n")
    windows.write_bytes(b"\xef\xbb\xbf[plant]\r\nmf = 15.5\r\n")
    outs = []
    for f in (plain, windows):
        proc = _run("--simulator", "lagrange", "--scenario", "small-angle-5deg", "--duration", "0.2", "--params",
                    str(f), "--out", str(tmp_path / f.stem), "--quiet")
        assert proc.returncode == 0, proc.stderr
        outs.append(json.loads((tmp_path / f.stem / "summary.json").read_text())["params"])
    assert outs[0] == outs[1] and outs[0]["plant"]["mf"] == 15.5


def test_a_real_syntax_error_after_a_bom_is_still_named_with_its_line_and_column(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_bytes(b"\xef\xbb\xbf[plant]\r\nmf = = 15.5\r\n")
    proc = _run("--params", str(bad), "--out", str(tmp_path / "o"))
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1
    assert f"{bad}: malformed TOML" in proc.stderr and "line 2, column 6" in proc.stderr


def test_a_duration_that_cannot_fit_in_memory_is_refused_up_front(tmp_path):
    proc = _run("--duration", "1e300", "--out", str(tmp_path / "o"))
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1, proc.stderr
    assert "GB of memory" in proc.stderr and "the longest run that fits is about" in proc.stderr
    assert not (tmp_path / "o").exists()


def test_a_long_pair_says_how_far_it_has_got(tmp_path):
    # (small-angle-5deg: no claim has its own runs on it)
    proc = _run("--simulator", "paper", "--scenario", "small-angle-5deg", "--duration", "70", "--out",
                str(tmp_path / "o"))
    assert proc.returncode == 0, proc.stderr
    assert "small-angle-5deg / lagrange (reference): 7 of 70 s" in proc.stderr
    assert "small-angle-5deg / paper: 7 of 70 s" in proc.stderr and "paper: 63 of 70 s" in proc.stderr


def test_a_users_file_in_the_report_folder_is_never_deleted(tmp_path):
    out = tmp_path / "rep"
    args = ["--simulator", "lagrange", "--scenario", "small-angle-5deg", "--duration", "0.1", "--out", str(out),
            "--quiet"]
    assert _run(*args).returncode == 0
    (out / "notes.txt").write_text("my notes")
    before = {p: p.read_bytes() for p in out.rglob("*") if p.is_file()}
    proc = _run(*args)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1
    assert f"--out {out}: the folder holds a file unicycle-xval did not write (notes.txt)" in proc.stderr
    assert {p: p.read_bytes() for p in out.rglob("*") if p.is_file()} == before  # refused before anything ran
    assert _run(*args, "--force").returncode == 0
    assert (out / "notes.txt").read_text() == "my notes" and (out / "summary.json").exists()
    assert _run(*args).returncode == 2  # still not the suite's: --force kept it, it did not adopt it


def test_a_failed_swap_on_a_read_only_mount_leaves_no_work_folder(tmp_path, monkeypatch, capsys):
    out = tmp_path / "rep"
    args = ["--simulator", "lagrange", "--scenario", "small-angle-5deg", "--duration", "0.1", "--out", str(out),
            "--quiet", "--jobs", "1"]
    assert main(args) == 0
    real = os.replace

    def read_only(src, dst):
        if Path(src) == out:
            raise OSError(errno.EROFS, "Read-only file system")
        return real(src, dst)

    monkeypatch.setattr(os, "replace", read_only)
    assert main(args) == 2
    assert "cannot write the report (Read-only file system)" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rep"]  # no .rep.old-* and no .rep.partial-* left


@pytest.mark.parametrize("command", ["compare", "sweep", "convergence", "model-card"])
def test_the_help_reads_well_in_a_terminal_and_ends_with_the_exit_codes(command):
    proc = subprocess.run([sys.executable, "-m", "unicycle_xval", command, "--help"], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0
    assert "``" not in proc.stdout and ":func:" not in proc.stdout
    assert proc.stdout.rstrip().splitlines()[-5].startswith("exit codes:")
    assert proc.stdout.rstrip().endswith("the previous output is left as it was")


def test_a_known_discrepancy_not_yet_shown_in_a_short_run_is_not_unexpected(tmp_path):
    """In 1 ms the cylinder ablation has not slipped yet: 'not reached in this duration', and exit 0."""
    out = tmp_path / "rep"
    proc = _run("--simulator", "pybullet-cylinder", "--scenario", "small-angle-5deg", "--duration", "0.001",
                "--out", str(out), "--quiet")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    (r,) = json.loads((out / "summary.json").read_text())["results"]
    assert r["verdict"] == "agree" and r["expected_verdict"] == "flagged"
    assert r["diagnosis"].startswith("not reached in this duration (0.001 s of 5 s)")
