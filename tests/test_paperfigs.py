"""The paper's figures redrawn (unicycle_xval.studies.paperfigs) and the command that writes docs/paper/."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from unicycle_xval.cli.paperfigs import main  # noqa: E402
from unicycle_xval.judge.compare import compare  # noqa: E402
from unicycle_xval.studies.paperfigs import PAPER_FIGURES, SCENARIOS_NEEDED, draw, make_figure  # noqa: E402
from unicycle_xval.core.params import DEFAULT  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
PNG = b"\x89PNG\r\n\x1a\n"

#: The paper's axes, as its text gives them (time 0-5 s everywhere; Fig. 8 "only shows part of the y axis").
PAPER_Y = {8: (-0.4, 1.2), 13: (-100.0, 100.0), 14: (-100.0, 100.0)}
PAPER_TICKS = {7: [0, 1, 2, 3, 4], 8: [-0.4, -0.2, 0, 0.2, 0.4, 0.6, 0.8, 1.0, 1.2], 10: [0, 1, 2, 3, 4],
               13: [-100, -50, 0, 50, 100], 14: [-100, -50, 0, 50, 100]}
PAPER_LEGEND = {7: ["Pitch Angle (Radians)", "X Position (m)"],
                8: ["Pitch Angle (Radians)", "X Position (m)", "Control Signal (V)"],
                10: ["Pitch Angle (Radians)", "X Position (m)"],
                13: ["Pitch Angle (Degrees)", "Control Signal (V)"],
                14: ["Pitch Angle (Degrees)", "Control Signal (V)"]}


@pytest.fixture(scope="module")
def comparison():
    """The five figures' scenarios on paper and mujoco against lagrange (~3 s)."""
    return compare(list(SCENARIOS_NEEDED), ["paper", "mujoco"], params=DEFAULT)


@pytest.fixture(scope="module")
def figures(comparison):
    figs = {n: make_figure(comparison, n) for n in PAPER_FIGURES}
    yield figs
    for f in figs.values():
        plt.close(f)


def test_the_five_figures_are_written(comparison, tmp_path):
    paths = draw(comparison, tmp_path / "paper")
    assert [p.name for p in paths] == ["fig7.png", "fig8.png", "fig10.png", "fig13.png", "fig14.png"]
    for p in paths:
        data = p.read_bytes()
        assert data.startswith(PNG) and len(data) > 20_000
    assert not [p for p in (tmp_path / "paper").iterdir() if p.name.startswith(".")]  # no temporary files left


@pytest.mark.parametrize("number", [7, 8, 10, 13, 14])
def test_each_figure_has_the_paper_axes_and_legend(figures, number):
    ax = figures[number].axes[0]
    assert ax.get_xlim() == (0.0, 5.0)
    assert ax.get_ylim() == PAPER_Y.get(number, (-0.5, 4.0))
    assert list(ax.get_yticks()) == pytest.approx(PAPER_TICKS[number])
    assert ax.get_ylabel() == "Amplitude" and ax.get_xlabel().startswith("Time")
    quantity, simulators = ax.get_legend(), [a for a in ax.artists if isinstance(a, matplotlib.legend.Legend)]
    labels = [t.get_text() for leg in [*simulators, quantity] for t in leg.get_texts()]
    for words in PAPER_LEGEND[number]:
        assert words in labels
    for name in ("paper", "mujoco", "lagrange (reference, on top)"):
        assert name in labels


@pytest.mark.parametrize("number", [7, 8, 14])
def test_the_legends_sit_outside_the_curves(figures, number):
    fig = figures[number]
    fig.canvas.draw()
    ax = fig.axes[0]
    right = ax.get_window_extent().x1
    for leg in [ax.get_legend(), *[a for a in ax.artists if isinstance(a, matplotlib.legend.Legend)]]:
        assert leg.get_window_extent().x0 >= right


def test_every_simulator_is_overlaid_and_the_reference_is_on_top(comparison, figures):
    ax = figures[8].axes[0]
    lines = ax.get_lines()
    assert len(lines) == 3 * 3  # (paper, mujoco, lagrange) x (pitch, x, u)
    top = max(lines, key=lambda line: line.get_zorder())
    ref = comparison.references["fig8-closed-loop"]
    on_top = [line for line in lines if line.get_zorder() == top.get_zorder()]
    assert len(on_top) == 3
    pitch = next(line for line in on_top if line.get_linestyle() == "-")
    t, y = pitch.get_data()
    assert np.interp(0.5, t, y) == pytest.approx(np.interp(0.5, ref.t, ref.phi), abs=1e-3)


def test_figures_13_and_14_plot_the_pitch_in_degrees(comparison, figures):
    ax = figures[14].axes[0]
    ref = comparison.references["fig14-clamped-30deg"]
    pitch = [line for line in ax.get_lines() if line.get_linestyle() == "-" and line.get_zorder() == 10][0]
    assert pitch.get_ydata()[0] == pytest.approx(np.degrees(ref.phi[0]))  # -30 deg, on the -100..100 axis


def test_the_saturated_start_is_noted_off_the_scale(figures):
    texts = " ".join(" ".join(t.get_text() for t in figures[8].texts).split())  # unwrapped
    assert "Off the scale" in texts and "Control Signal down to -100 V: every simulator" in texts


def test_the_command_writes_the_docs_folder(tmp_path, capsys):
    out = tmp_path / "docs" / "paper"
    code = main(["--out", str(out), "--simulator", "paper", "--simulator", "mujoco", "--duration", "1",
                 "--jobs", "1", "--quiet"])
    assert code == 0
    names = sorted(p.name for p in out.iterdir())
    assert names == ["README.md", "claims.json", "fig10.png", "fig13.png", "fig14.png", "fig7.png", "fig8.png"]
    readme = (out / "README.md").read_text(encoding="utf-8")
    assert "regenerated, not hand-edited" in readme and "python scripts/paperfigs.py" in readme
    for n in (7, 8, 10, 13, 14):
        assert f"![Fig. {n} redrawn](fig{n}.png)" in readme
    claims = json.loads((out / "claims.json").read_text(encoding="utf-8"))
    assert {c["id"] for c in claims} >= {"fig7-rest-inverted", "fig8-minimal-overshoot", "equations-verified"}
    stdout = capsys.readouterr().out
    assert "fig7-rest-inverted" in stdout and "not checkable" in stdout  # 1 s cannot show the rest


@pytest.mark.parametrize("argv, words", [
    (["--simulator", "no-such"], "--simulator: unknown simulator 'no-such'"),
    (["--duration", "-1"], "--duration"),
    (["--reference", "nope"], "--reference: unknown reference 'nope'"),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys, argv, words):
    assert main(["--out", str(tmp_path / "x"), *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert words in err and len(err.splitlines()) == 1
    assert not (tmp_path / "x").exists()


def test_the_script_is_a_thin_wrapper():
    proc = subprocess.run([sys.executable, str(ROOT / "scripts" / "paperfigs.py"), "--help"], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0 and "--out" in proc.stdout and "docs/paper" in proc.stdout


def test_the_figures_are_a_report_section(comparison, tmp_path):
    """In the default report: "The paper's figures", each drawn into figures/paper/, the claims about it named."""
    from unicycle_xval.studies.paperfigs import PaperFiguresSection
    from unicycle_xval.report.document import Figure, Heading

    claims = [{"id": "fig7-rest-inverted", "where": "Sec. 6.1, Fig. 7", "verdict": "holds"}]
    section = PaperFiguresSection(comparison, claims)
    assert section.key == "paper_figures" and section.placement == "top"
    assert [f["file"] for f in section.to_json()["figures"]] == [f"figures/paper/fig{n}.png" for n in PAPER_FIGURES]
    blocks = section.blocks(tmp_path / "figures")
    assert isinstance(blocks[0], Heading) and blocks[0].text == "The paper's figures"
    figures = [b.path for b in blocks if isinstance(b, Figure)]
    assert [p.name for p in figures] == [f"fig{n}.png" for n in PAPER_FIGURES]
    assert all(p.parent == tmp_path / "figures" / "paper" and p.read_bytes()[:8] == PNG for p in figures)
    assert any("`fig7-rest-inverted` **holds**" in getattr(b, "text", "") for b in blocks)


def test_a_run_without_a_figure_scenario_says_which_are_not_drawn(tmp_path):
    from unicycle_xval.studies.paperfigs import PaperFiguresSection

    small = compare(["fig7-open-loop"], ["paper"], params=DEFAULT)
    section = PaperFiguresSection(small)
    assert [f["number"] for f in section.to_json()["figures"]] == [7]
    assert {f["number"] for f in section.to_json()["not_drawn"]} == {8, 10, 13, 14}
    texts = [getattr(b, "text", "") for b in section.blocks(tmp_path)]
    assert any(t.startswith("Not drawn") and "Fig. 14" in t for t in texts)
