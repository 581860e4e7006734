"""Videos of a trajectory (unicycle_xval.report.animate): written where an OpenGL context exists (EGL on this CPU-only
machine), a valid MP4 / GIF with one frame per 1/fps s; where no context exists, None with a one-line note.

The writers (imageio-ffmpeg for MP4, Pillow for GIF) are test dependencies: under CI (the environment variable CI
set) a missing one fails, elsewhere the test skips and says why.
"""

from __future__ import annotations

import dataclasses
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from unicycle_xval.report import animate
from unicycle_xval.core.loop import simulate
from unicycle_xval.core.params import DEFAULT
from unicycle_xval.integrations.pytest_plugin import require
from unicycle_xval.core.scenarios import SCENARIOS
from unicycle_xval.core.simulators import make_plant
from unicycle_xval.core.trajectory import Trajectory

NO_GL = animate.available()


def _run(simulator: str, scenario: str, duration: float = 1.0) -> Trajectory:
    sc = dataclasses.replace(SCENARIOS[scenario], duration_s=duration)
    with make_plant(simulator, DEFAULT) as plant:
        return simulate(plant, sc, DEFAULT)


@pytest.fixture(scope="module")
def fig8():
    return _run("lagrange", "fig8-closed-loop")


@pytest.fixture(scope="module")
def fig8_paper():
    return _run("paper", "fig8-closed-loop")


def _needs_gl():
    from conftest import require_that

    require_that(NO_GL is None, what=f"an offscreen OpenGL context (EGL or OSMesa; here: {NO_GL})")


def test_the_frames_follow_the_run_in_real_time(fig8):
    times = animate.frame_times(fig8, 25)
    assert len(times) == 26 and times[-1] == pytest.approx(1.0)
    assert len(animate.frame_times(fig8, 25, duration=0.5)) == 13


def test_an_mp4_is_written_with_the_expected_frames(fig8, tmp_path):
    _needs_gl()
    ffmpeg = require("imageio_ffmpeg", "imageio-ffmpeg writes the MP4 (pip install imageio-ffmpeg)")
    path = animate.render_video(fig8, DEFAULT, tmp_path / "fig8.mp4")
    assert path == tmp_path / "fig8.mp4"
    data = path.read_bytes()
    assert data[4:8] == b"ftyp"  # an ISO media (MP4) file
    frames, seconds = ffmpeg.count_frames_and_secs(str(path))
    assert frames == 26 and seconds == pytest.approx(26 / 25, abs=0.05)
    reader = ffmpeg.read_frames(str(path))
    meta = next(reader)
    assert tuple(meta["size"]) == animate.DEFAULT_SIZE
    reader.close()
    assert [p.name for p in tmp_path.iterdir()] == ["fig8.mp4"]  # no temporary file left


def test_a_gif_with_a_ghost_is_written(fig8, fig8_paper, tmp_path):
    _needs_gl()
    image = require("PIL.Image", "Pillow writes the GIF (pip install Pillow)")
    path = animate.render_video(fig8_paper, DEFAULT, tmp_path / "pair.gif", ghost=fig8, duration=0.6)
    assert path is not None and path.read_bytes()[:6] in (b"GIF87a", b"GIF89a")
    with image.open(path) as im:
        assert im.n_frames == 16 and im.size == animate.DEFAULT_SIZE


def test_the_ghost_is_a_second_body(fig8, fig8_paper):
    _needs_gl()
    alone = animate.render_frames(fig8_paper, DEFAULT, fps=5, duration=0.4, label=False)
    pair = animate.render_frames(fig8_paper, DEFAULT, ghost=fig8, fps=5, duration=0.4, label=False)
    assert len(alone) == len(pair) == 3
    blue = [(f[..., 2].astype(int) - f[..., 0].astype(int) > 60).sum() for f in (alone[1], pair[1])]
    assert blue[1] > blue[0] + 200  # the translucent blue copy is drawn
    model = animate.scene_model(DEFAULT, ghost=True)
    names = {model.joint(i).name for i in range(model.njnt)}
    assert {"slide_x", "pitch", "wheel_hinge", "ghost_slide_x", "ghost_pitch", "ghost_wheel_hinge"} <= names


def test_positive_pitch_leans_left_as_in_the_paper(tmp_path):
    """The camera looks along -y: +x is to the left and positive pitch anticlockwise (the paper's Figure 4)."""
    _needs_gl()
    t = np.array([0.0, 0.04])
    frames = {}
    for sign in (+1, -1):
        phi = np.full(2, sign * math.radians(40.0))
        traj = Trajectory(t=t, state=np.column_stack([np.zeros(2), phi, np.zeros(2), np.zeros(2)]), x=np.zeros(2),
                          u=np.zeros(2), tau=np.zeros(2))
        (frame,) = animate.render_frames(traj, DEFAULT, fps=1, label=False)
        frames[sign] = frame.astype(int).sum(axis=2)
    rod = {sign: np.nonzero(frames[sign] < frames[-sign] - 60)[1] for sign in (+1, -1)}  # darker: the rod is there
    assert rod[+1].size > 100 and rod[-1].size > 100
    centre = frames[+1].shape[1] / 2
    assert rod[+1].mean() < centre < rod[-1].mean()


def test_without_gl_render_video_returns_none_with_a_note(fig8, tmp_path, monkeypatch, capsys):
    def no_context(width, height):
        raise animate.RenderUnavailable("no OpenGL context (egl: test)")

    monkeypatch.setattr(animate, "_gl_context", no_context)
    assert animate.render_video(fig8, DEFAULT, tmp_path / "x.gif") is None
    err = capsys.readouterr().err
    assert err.startswith("animate: note: no OpenGL context") and len(err.strip().splitlines()) == 1
    assert not list(tmp_path.iterdir())


def test_a_missing_writer_is_a_note_too(fig8, tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)  # import fails
    assert animate.render_video(fig8, DEFAULT, tmp_path / "x.mp4") is None
    err = capsys.readouterr().err
    assert "pip install imageio-ffmpeg" in err and len(err.strip().splitlines()) == 1
    assert "imageio-ffmpeg" in animate.available("mp4") or NO_GL is not None


def test_without_gl_in_a_fresh_process():
    """MUJOCO_GL=disable: available() says why, render_video returns None and never raises."""
    code = ("import sys; from unicycle_xval.report import animate; from unicycle_xval.core.params import DEFAULT\n"
            "import numpy as np; from unicycle_xval.core.trajectory import Trajectory\n"
            "t = np.array([0.0, 0.04]); z = np.zeros(2)\n"
            "tr = Trajectory(t=t, state=np.zeros((2, 4)), x=z, u=z, tau=z)\n"
            "print(animate.available()); print(animate.render_video(tr, DEFAULT, sys.argv[1]))")
    env = {**os.environ, "MUJOCO_GL": "disable"}
    proc = subprocess.run([sys.executable, "-c", code, os.devnull + ".gif"], capture_output=True, text=True,
                          env=env, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.splitlines() == ["rendering is disabled (MUJOCO_GL=disable)", "None"]
    assert "animate: note: rendering is disabled" in proc.stderr


def test_bad_arguments_are_errors(fig8, tmp_path):
    with pytest.raises(ValueError, match="unknown video format"):
        animate.render_video(fig8, DEFAULT, tmp_path / "x.avi")
    with pytest.raises(ValueError, match="even width and height"):
        animate.render_video(fig8, DEFAULT, tmp_path / "x.mp4", size=(321, 240))
    assert animate.available("avi").startswith("unknown video format") or NO_GL is not None


# --- the report's video ---------------------------------------------------------------------------------------
def _comparison(duration: float = 1.0):
    from unicycle_xval.judge.compare import compare

    sc = dataclasses.replace(SCENARIOS["fig7-open-loop"], duration_s=duration)
    return compare([sc], ["paper"], params=DEFAULT)


@pytest.fixture(scope="module")
def fig7_comparison():
    return _comparison()


def test_the_report_shows_the_headline_pair_and_visible_unexpected_ones(fig7_comparison):
    (clip,) = animate.report_clips(fig7_comparison)
    assert (clip.scenario, clip.simulator, clip.ghost) == ("fig7-open-loop", "lagrange", "paper")
    assert clip.file == "fig7-open-loop--lagrange-vs-paper.mp4"
    paper = next(r for r in fig7_comparison.results if r.simulator == "paper")
    odd = dataclasses.replace(paper, expected="agree", lenient=False)  # flagged, 57 deg: unexpected and visible
    faint = dataclasses.replace(odd, simulator="mujoco", metrics={**odd.metrics, "max_abs_phi_err_deg": 0.5})
    changed = dataclasses.replace(fig7_comparison, results=[odd, faint])
    clips = animate.report_clips(changed)
    assert [(c.simulator, c.ghost) for c in clips] == [("lagrange", "paper"), ("paper", "lagrange")]
    assert "UNEXPECTED" in clips[1].why


def test_no_video_renders_nothing(fig7_comparison, tmp_path):
    section = animate.VideoSection(fig7_comparison, enabled=False)
    texts = [getattr(b, "text", "") for b in section.blocks(tmp_path)]
    assert any("--no-video" in t for t in texts) and not list(tmp_path.iterdir())
    assert section.to_json()["note"] == "skipped (--no-video)"
    assert section.to_json()["clips"][0]["written"] is False


def test_without_gl_the_report_says_why_in_one_line(fig7_comparison, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(animate, "available", lambda format=None: "no OpenGL context (egl: test)")
    section = animate.VideoSection(fig7_comparison, prog="compare.py")
    blocks = section.blocks(tmp_path)
    err = capsys.readouterr().err
    assert err.startswith("compare.py: note: no video (no OpenGL context") and len(err.strip().splitlines()) == 1
    assert any("no OpenGL context" in getattr(b, "text", "") for b in blocks) and not list(tmp_path.iterdir())
    assert section.to_json()["note"] == "no OpenGL context (egl: test)"


def test_a_renderer_that_fails_is_a_note_not_a_failure(fig7_comparison, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(animate, "available", lambda format=None: None)

    def broken(*args, **kwargs):
        raise RuntimeError("GL went away")

    monkeypatch.setattr(animate, "render_video", broken)
    blocks = animate.VideoSection(fig7_comparison).blocks(tmp_path)
    assert any("GL went away" in getattr(b, "text", "") for b in blocks)
    assert "GL went away" in capsys.readouterr().err


def test_the_report_embeds_the_video(fig7_comparison, tmp_path):
    _needs_gl()
    require("imageio_ffmpeg", "imageio-ffmpeg writes the MP4 (pip install imageio-ffmpeg)")
    from unicycle_xval.report.document import Video, to_html, to_markdown

    section = animate.VideoSection(fig7_comparison)
    (video,) = [b for b in section.blocks(tmp_path / "figures") if isinstance(b, Video)]
    assert video.path.read_bytes()[4:8] == b"ftyp" and video.poster.read_bytes()[:4] == b"\x89PNG"
    assert video.path.stat().st_size < 500_000  # small enough to embed
    page = to_html([video], title="t")
    assert '<video controls' in page and 'src="data:video/mp4;base64,' in page and 'poster="data:image/png' in page
    assert "(figures/fig7-open-loop--lagrange-vs-paper.mp4)" in to_markdown([video], tmp_path)
    assert section.to_json()["clips"][0]["written"] is True


def test_without_ffmpeg_the_report_embeds_a_gif(fig7_comparison, tmp_path, monkeypatch):
    """`pip install .` alone has no imageio-ffmpeg: the report's video is then an animated GIF through Pillow."""
    _needs_gl()
    from unicycle_xval.report.document import Video, to_html

    real = animate.available
    monkeypatch.setattr(animate, "available", lambda format=None: (
        "no .mp4 writer (test): pip install imageio-ffmpeg" if format == "mp4" else real(format)))
    section = animate.VideoSection(fig7_comparison)
    (video,) = [b for b in section.blocks(tmp_path) if isinstance(b, Video)]
    assert video.path.name == "fig7-open-loop--lagrange-vs-paper.gif" and video.path.read_bytes()[:6] == b"GIF89a"
    assert 'src="data:image/gif;base64,' in to_html([video], title="t")
    (clip,) = section.to_json()["clips"]
    assert clip["file"] == "figures/fig7-open-loop--lagrange-vs-paper.gif" and clip["written"] is True
