"""The report (unicycle_xval.report.build): report.html is self-contained and well-formed, and the fixes a new user asked
for hold: the pairs' bars on the error plots, (known) and UNEXPECTED cells in different colours, one unit per
quantity, exact zeros said as such, each known discrepancy explained once, and the provenance at the top."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from unicycle_xval.report import build, document, plots, provenance
from unicycle_xval.judge.compare import compare
from unicycle_xval.report.outputs import write_outputs
from unicycle_xval.core.params import DEFAULT

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "compare.py"


@pytest.fixture(scope="module")
def comparison():
    """The analytic models only (fast): paper flagged (a known discrepancy) on two scenarios, exact zeros on the
    hold and for the reference against itself."""
    return compare(["fig7-open-loop", "small-angle-5deg", "fig9-unpowered-hold"], ["paper", "lagrange"],
                   params=DEFAULT)


@pytest.fixture(scope="module")
def written(comparison, tmp_path_factory):
    out = tmp_path_factory.mktemp("report") / "rep"
    write_outputs(comparison, out)
    return out


def _parse(path: Path):
    """report.html parsed strictly: a mis-nested or unclosed tag is an error."""
    from conftest import require

    etree = require("lxml.etree", why="the strict HTML parser of the report's checks")
    return etree.fromstring(path.read_bytes(), etree.HTMLParser(recover=False, encoding="utf-8"))


def test_the_html_is_self_contained_and_well_formed(written):
    doc = _parse(written / "report.html")
    assert doc.xpath("//title/text()") == ["unicycle-xval report"]
    for element in doc.xpath("//*[@src or @href]"):
        for attr in ("src", "href"):
            value = element.get(attr)
            if value is not None:
                assert not re.match(r"(?i)\s*(https?:)?//", value), f"external {attr}: {value[:80]}"
    images = doc.xpath("//img")
    assert images and all(img.get("src").startswith("data:image/png;base64,") for img in images)
    assert not doc.xpath("//link[@rel='stylesheet'] | //script[@src]")


def _cells(doc, text: str) -> list:
    return [td for td in doc.xpath("//table[contains(@class, 'matrix')]//td") if text in "".join(td.itertext())]


def test_known_and_unexpected_cells_have_different_colours(comparison, tmp_path):
    unexpected = dataclasses.replace(comparison.results[1], expected="flagged", lenient=False)  # lagrange: agrees
    changed = dataclasses.replace(comparison, results=[comparison.results[0], unexpected, *comparison.results[2:]])
    assert not unexpected.as_expected and comparison.results[0].verdict == "flagged"
    build.write_report(changed, tmp_path)
    doc = _parse(tmp_path / "report.html")
    known = _cells(doc, "(known)")[0]
    (odd,) = _cells(doc, "UNEXPECTED")
    agree = next(td for td in _cells(doc, "agree") if "UNEXPECTED" not in "".join(td.itertext()))
    colours = {name: re.search(r"background:\s*([^;\"]+)", td.get("style")).group(1)
               for name, td in (("known", known), ("unexpected", odd), ("agree", agree))}
    assert len(set(colours.values())) == 3, colours
    assert "unexpected" in odd.get("class") and "1 UNEXPECTED verdict" in (tmp_path / "report.md").read_text()


def test_each_known_discrepancy_is_explained_once(comparison, written):
    reasons = {r.expected_reason for r in comparison.results if r.verdict == "flagged"}
    assert reasons and all(reasons)
    md = (written / "report.md").read_text(encoding="utf-8")
    for reason in reasons:
        assert md.count(reason.rstrip(".")) == 1  # in "Known discrepancies", nowhere else
    assert "## Known discrepancies" in md and md.count("Known discrepancy K1 (see *Known discrepancies*)") == 2
    summary = json.loads((written / "summary.json").read_text())
    assert all(reason.rstrip(".") in r["diagnosis"] for r in summary["results"]  # summary.json keeps the full text
               for reason in [r["expected_reason"]] if r["verdict"] == "flagged")


def test_an_exact_zero_is_said_to_be_exact(comparison, written):
    md = (written / "report.md").read_text(encoding="utf-8")
    hold = next(line for line in md.splitlines() if line.startswith("| fig9-unpowered-hold |"))
    assert hold.count("exactly 0") == 2  # paper and lagrange hold the frame exactly where the reference does
    ref = comparison.references["fig9-unpowered-hold"]
    sometimes = np.where(np.arange(len(ref)) % 2 == 1, 1e-3, 0.0)
    exact, gaps = plots.zero_errors({"paper": ref.phi - ref.phi, "other": sometimes, "never": sometimes + 1e-9})
    assert exact == ["paper"] and gaps == ["other"]
    even = sometimes[: len(sometimes) // 2 * 2]
    assert plots.zero_errors({"other": even}, step=2) == ([], [])  # the plotted envelope has no zero


def test_the_error_plots_draw_each_pairs_bar(comparison, tmp_path, monkeypatch):
    drawn = []
    from matplotlib.axes import Axes

    original = Axes.axhline

    def spy(self, y=0, *args, **kwargs):
        drawn.append(y)
        return original(self, y, *args, **kwargs)

    monkeypatch.setattr(Axes, "axhline", spy)
    formatters = []  # the log axes' labels (test_the_log_axes_label_powers_of_ten_in_superscripts)
    monkeypatch.setattr(plots.atomic, "save_figure", lambda fig, path, **kw: formatters.extend(
        type(ax.yaxis.get_major_formatter()) for ax in fig.axes if ax.get_yscale() == "log"))
    results = [r for r in comparison.results if r.scenario == "small-angle-5deg"]
    plots._plots(comparison, "small-angle-5deg", results, tmp_path)
    assert formatters == [plots.PowerFormatter] * 2
    paper = next(r for r in results if r.simulator == "paper")
    assert paper.bars["max_abs_phi_err_deg"].bound in drawn  # deg
    assert paper.bars["max_abs_x_err_m"].bound * 1e3 in drawn  # mm, as the axis and the tables


def test_one_unit_per_quantity(written):
    md = (written / "report.md").read_text(encoding="utf-8")
    assert r"max \|Δφ̇\| [deg/s]" in md and "[rad/s]" not in md.split("## Parameters")[0]
    assert r"max \|Δx\| [mm]" in md and "x bar [mm]" in md and " [m]" not in md.split("## Parameters")[0]


def test_the_provenance_is_at_the_top_with_the_files_sha256(tmp_path):
    params = tmp_path / "heavy.toml"
    params.write_text("[plant]\nmf = 15.5\n")
    out = tmp_path / "rep"
    proc = subprocess.run([sys.executable, str(SCRIPT), "--simulator", "paper", "--scenario", "small-angle-5deg",
                           "--duration", "1", "--params", str(params), "--no-video", "--quiet", "--jobs", "1",
                           "--out", str(out)], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    digest = hashlib.sha256(params.read_bytes()).hexdigest()
    md = (out / "report.md").read_text(encoding="utf-8")
    top = md.split("## Verdicts")[0]
    assert digest in top and str(params) in top
    assert f"python scripts/compare.py --simulator paper --scenario small-angle-5deg --duration 1 --params {params} " \
           "--no-video" in top  # --quiet, --jobs and --out change nothing the report holds: not recorded
    assert re.search(r"\| date \| \d{4}-\d\d-\d\d \|", top) and "unicycle-xval " in top
    summary = json.loads((out / "summary.json").read_text())
    prov = summary["provenance"]
    assert {"role": "parameter file", "path": str(params), "sha256": digest} in prov["files"]
    assert any(f["role"].startswith("tolerance file") and len(f["sha256"]) == 64 for f in prov["files"])
    assert prov["git"] is None or re.fullmatch(r"[0-9a-f]{40}", prov["git"]["commit"])
    # the run's claims are in summary.json, the paper's figures in the report; --no-video renders none
    assert {c["id"] for c in summary["paper_claims"]} >= {"fig7-rest-inverted", "equations-verified"}
    assert next(c for c in summary["paper_claims"] if c["id"] == "fig7-rest-inverted")["verdict"] == "not checkable"
    assert "## The paper's claims, checked" in md and "## The paper's figures" in md
    assert summary["videos"]["note"] == "skipped (--no-video)" and not list(out.rglob("*.mp4"))


def test_without_git_the_provenance_says_so(monkeypatch):
    provenance.git_revision.cache_clear()
    monkeypatch.setenv("PATH", "/nonexistent")
    try:
        assert provenance.git_revision() is None
        rows = provenance.Provenance().blocks()[0].rows
        assert ["git commit", "not a git checkout (or no git)"] in rows
    finally:
        provenance.git_revision.cache_clear()


def test_numbers_are_never_broken_across_lines():
    html = document.to_html([document.Text("from -0.09 to 1.8e-08 mm"),
                           document.Table(["a"], [["7.9e-05°"]], numeric=(0,))], title="t")
    assert '<span class="n">-0.09</span>' in html and '<span class="n">1.8e-08</span>' in html
    assert '<td class="num">' in html and "td.num,.n{white-space:nowrap}" in html


def test_no_plots_leaves_the_figures_out_and_every_number_as_it_was(tmp_path, capsys):
    """``--no-plots``: no PNG, the report says where each figure would be (the scenario's and the paper's), and
    summary.json is the run's with plots but for the command line and the paper figures' list."""
    from unicycle_xval.cli.compare import main

    args = ["--simulator", "paper", "--simulator", "lagrange", "--scenario", "fig14-clamped-30deg", "--duration",
            "0.5", "--no-video", "--jobs", "1", "--quiet"]
    assert main([*args, "--out", str(tmp_path / "with")]) == 0  # paper flagged, as expected (known)
    assert main([*args, "--no-plots", "--out", str(tmp_path / "without")]) == 0
    capsys.readouterr()
    drawn = sorted(p.relative_to(tmp_path / "with").as_posix() for p in (tmp_path / "with").rglob("*.png"))
    assert "figures/fig14-clamped-30deg.png" in drawn and any(p.startswith("figures/paper/") for p in drawn)
    assert not list((tmp_path / "without").rglob("*.png"))
    text = (tmp_path / "without" / "report.md").read_text()
    assert text.count(build.NOT_DRAWN) == 2 and "](figures/" not in text
    with_, without = (json.loads((tmp_path / d / "summary.json").read_text()) for d in ("with", "without"))
    assert without["provenance"]["command"] == with_["provenance"]["command"] + " --no-plots"
    said = [f["number"] for f in without["paper_figures"]["not_drawn"] if "--no-plots" in f["why"]]
    assert said == [f["number"] for f in with_["paper_figures"]["figures"]] == [14]
    assert not without["paper_figures"]["figures"]
    for summary in (with_, without):
        del summary["provenance"], summary["paper_figures"]
    assert with_ == without


@pytest.mark.parametrize("low, high, expected", [(1e-12, 1.0, {"10⁻¹²", "10⁻⁶", "10⁰"}),
                                                 (2e-5, 6e-5, {"2×10⁻⁵", "4×10⁻⁵", "6×10⁻⁵"})])
def test_the_log_axes_label_powers_of_ten_in_superscripts(low, high, expected):
    """The error plots' log axes: 10^n at the decades (and m x 10^n on an axis shorter than a decade), written in
    Unicode superscripts, so that no label goes through mathtext (plots.PowerFormatter)."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    try:
        ax.semilogy([0.0, 1.0], [low, high])
        ax.yaxis.set_major_formatter(plots.PowerFormatter())
        ax.yaxis.set_minor_formatter(plots.PowerFormatter(labelOnlyBase=False))
        fig.canvas.draw()
        labels = {t.get_text() for t in ax.get_yticklabels(minor=False) + ax.get_yticklabels(minor=True)} - {""}
    finally:
        plt.close(fig)
    assert expected <= labels and not any("$" in s for s in labels), labels
