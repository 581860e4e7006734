"""Render any simulator's trajectory as a short video with MuJoCo's offscreen renderer.

The scene is the suite's MJCF on its floor (``models/scene.xml`` through
:func:`unicycle_xval.engines.mujoco_model.build_spec` with ``contact=True``), built from the parameters in use and only
posed, never simulated: each frame sets ``slide_x = x``, ``slide_z = 0``, ``pitch = phi`` and ``wheel_hinge =
theta - phi`` from the trajectory (interpolated at the frame times, real time) and renders. So any simulator's run
renders the same way, whatever its engine. The camera looks along -y at the axle and follows it in x: +x is to the
left and positive pitch is anticlockwise, as in the paper's Figure 4. The floor is drawn translucent, since the
frame swings through it (frame-ground collision is off in every model, as in the paper).

``ghost``: a second trajectory (e.g. the reference of a flagged pair) drawn as a translucent blue copy of the
unicycle in the same scene (attached to the spec with :meth:`mujoco.MjSpec.attach`), so the two can be told apart
where they differ and coincide where they agree.

Output by the path's suffix: ``.mp4`` (H.264, through ``imageio-ffmpeg``, whose wheel carries ffmpeg) or ``.gif``
(Pillow), written atomically. Rendering needs an OpenGL context: ``MUJOCO_GL=egl`` (set here if unset, before MuJoCo
is imported) works headless on a CPU, OSMesa is the fallback. With no context, or no writer for the format,
:func:`render_video` prints one line saying why and returns None; :func:`available` says so up front.
"""

from __future__ import annotations

import importlib
import os
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

if "mujoco" not in sys.modules:  # MuJoCo picks its default GL backend when first imported
    os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402

from ..core import atomic  # noqa: E402
from ..core.params import Params  # noqa: E402
from ..core.trajectory import Trajectory  # noqa: E402

#: The video formats by suffix, and the package each needs.
FORMATS: dict[str, str] = {".mp4": "imageio-ffmpeg", ".gif": "Pillow"}
DEFAULT_SIZE = (320, 240)  # width, height [pixels]
DEFAULT_FPS = 25
#: The ghost's colour: translucent blue.
GHOST_RGBA = (0.25, 0.55, 1.0, 0.35)
#: The ghost sits this far in front of the solid copy [m] (the tyre is 4 cm wide).
GHOST_OFFSET_Y = 0.06
_DISABLED = ("disable", "disabled", "off", "false", "0")
_PREFIX = "ghost_"


class RenderUnavailable(RuntimeError):
    """No OpenGL context, or no writer for the format: the message says which and why."""


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split()) or exc.__class__.__name__
    return f"{exc.__class__.__name__}: {text}" if exc.__class__.__name__ not in text else text


def _backends() -> list[str]:
    """The GL backends to try, in order: MUJOCO_GL's if it names one, then EGL, then OSMesa."""
    want = os.environ.get("MUJOCO_GL", "").strip().lower()
    if want in _DISABLED:
        raise RenderUnavailable(f"rendering is disabled (MUJOCO_GL={os.environ.get('MUJOCO_GL')})")
    order = [want] if want in ("egl", "osmesa", "glfw") else []
    return list(dict.fromkeys(order + ["egl", "osmesa"]))


def _gl_context(width: int, height: int) -> Any:
    """A current offscreen OpenGL context, from the first backend that gives one."""
    return _first_context(width, height)[1]


def _first_context(width: int, height: int) -> tuple[str, Any]:
    errors = []
    for backend in _backends():
        try:
            module = importlib.import_module(f"mujoco.{backend}")
            ctx = module.GLContext(width, height)
            ctx.make_current()
            return backend, ctx
        except Exception as exc:  # noqa: BLE001 - any backend failure means: try the next one
            errors.append(f"{backend}: {_one_line(exc)}")
    raise RenderUnavailable("no OpenGL context (" + "; ".join(errors) + ")")


_BACKEND: dict[str, str] = {}


def backend() -> str:
    """The package's one rendering policy, for any client that makes its own context (the Gymnasium environment):
    the name of the first GL backend that gives an offscreen context, the user's ``MUJOCO_GL`` first, then EGL,
    then OSMesa; :class:`RenderUnavailable` (one line, each backend's reason) when none does. Probed once per
    process (a 16 x 16 context, freed)."""
    key = os.environ.get("MUJOCO_GL", "")
    if key not in _BACKEND:
        name, ctx = _first_context(16, 16)
        ctx.free()
        _BACKEND[key] = name
    return _BACKEND[key]


def _writer(suffix: str) -> None:
    """Raise :class:`RenderUnavailable` when the writer for ``suffix`` is not installed."""
    try:
        if suffix == ".mp4":
            import imageio_ffmpeg

            imageio_ffmpeg.get_ffmpeg_exe()
        else:
            import PIL.Image  # noqa: F401
    except Exception as exc:  # noqa: BLE001 - ImportError, or imageio-ffmpeg without its binary
        raise RenderUnavailable(f"no {suffix} writer ({_one_line(exc)}): pip install {FORMATS[suffix]}") from None


_CHECKED: dict[str, str | None] = {}


def available(format: str | None = None) -> str | None:  # noqa: A002 - the word users know
    """None when videos can be rendered (an OpenGL context can be made and, if ``format`` (``"mp4"`` or ``"gif"``)
    is given, its writer is installed), else why not, on one line."""
    key = f"gl:{os.environ.get('MUJOCO_GL', '')}"
    if key not in _CHECKED:
        try:
            import mujoco

            ctx = _gl_context(16, 16)
            try:
                model = mujoco.MjModel.from_xml_string("<mujoco><worldbody><geom size='1'/></worldbody></mujoco>")
                mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_100).free()
            finally:
                ctx.free()
            _CHECKED[key] = None
        except RenderUnavailable as exc:
            _CHECKED[key] = str(exc)
        except Exception as exc:  # noqa: BLE001
            _CHECKED[key] = f"no OpenGL context ({_one_line(exc)})"
    if _CHECKED[key] is not None or format is None:
        return _CHECKED[key]
    suffix = "." + format.lstrip(".").lower()
    if suffix not in FORMATS:
        return f"unknown video format {format!r} (expected one of: {', '.join(s[1:] for s in FORMATS)})"
    try:
        _writer(suffix)
    except RenderUnavailable as exc:
        return str(exc)
    return None


# --- the scene --------------------------------------------------------------------------------------------------
def scene_model(params: Params, *, ghost: bool = False) -> Any:
    """The MJCF scene of the suite's unicycle on its floor, built from ``params``, with a translucent second copy
    (joints prefixed ``ghost_``) when ``ghost``; compiled, for posing and rendering only."""
    import mujoco

    from ..engines.mujoco_model import build_spec

    spec = build_spec(params, contact=True)
    floor = spec.geom("floor")
    if floor is not None:  # the frame swings through the floor: let it be seen there
        spec.add_material(name="see_through_floor", rgba=[0.8, 0.83, 0.86, 0.45], emission=0.6, specular=0.0)
        floor.material = "see_through_floor"
    spec.add_texture(name="sky", type=mujoco.mjtTexture.mjTEXTURE_SKYBOX, builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
                     rgb1=[0.93, 0.95, 0.98], rgb2=[0.7, 0.77, 0.85], width=64, height=64)
    colours = {"tyre": [0.12, 0.12, 0.12, 1.0], "spoke": [0.9, 0.55, 0.1, 1.0], "frame_rod": [0.3, 0.3, 0.36, 1.0]}
    for geom in spec.geoms:
        if geom.name in colours:
            geom.group = 0  # the tyre is a collision geom (group 3), hidden by default
            geom.rgba = colours[geom.name]
    if ghost:
        child = build_spec(params, contact=False)
        for key in list(child.keys):
            child.delete(key)
        for geom in child.geoms:
            geom.rgba = list(GHOST_RGBA)
            geom.group = 0
            geom.contype, geom.conaffinity = 0, 0
        # In front of the solid copy (the camera is on +y), clear of its tyre: no depth fighting where they coincide.
        frame = spec.worldbody.add_frame(pos=[0.0, GHOST_OFFSET_Y, 0.0])
        spec.attach(child, prefix=_PREFIX, frame=frame)
    for key in list(spec.keys):  # keyframes would have to match the copy's joints; none is needed
        spec.delete(key)
    spec.visual.global_.offwidth = max(int(spec.visual.global_.offwidth), 1280)
    spec.visual.global_.offheight = max(int(spec.visual.global_.offheight), 960)
    return spec.compile()


def _qpos_index(model: Any, prefix: str = "") -> dict[str, int]:
    names = ("slide_x", "slide_z", "pitch", "wheel_hinge")
    out = {}
    for n in names:
        try:
            out[n] = int(model.jnt_qposadr[model.joint(prefix + n).id])
        except KeyError:
            pass
    return out


def _pose(qpos: np.ndarray, index: dict[str, int], x: float, theta: float, phi: float) -> None:
    if "slide_x" in index:
        qpos[index["slide_x"]] = x
    if "slide_z" in index:
        qpos[index["slide_z"]] = 0.0
    qpos[index["pitch"]] = phi
    qpos[index["wheel_hinge"]] = theta - phi


def frame_times(traj: Trajectory, fps: float, duration: float | None = None) -> np.ndarray:
    """The instants the frames show: 0, 1/fps, ... up to the end of the run (or ``duration``), real time."""
    end = float(traj.t[-1]) if duration is None else min(float(traj.t[-1]), float(duration))
    n = int(np.floor(end * fps + 1e-9)) + 1
    return np.arange(n) / float(fps)


def render_frames(traj: Trajectory, params: Params, *, ghost: Trajectory | None = None, fps: float = DEFAULT_FPS,
                  size: tuple[int, int] = DEFAULT_SIZE, duration: float | None = None, label: bool = True,
                  distance: float = 2.4, draft: bool = False) -> list[np.ndarray]:
    """The frames (height x width x 3, uint8) of :func:`render_video`; raises :class:`RenderUnavailable` without an
    OpenGL context. ``draft``: no anti-aliasing, shadows or reflections (several times faster in a software GL such
    as llvmpipe, for the report's video)."""
    import mujoco

    width, height = int(size[0]), int(size[1])
    model = scene_model(params, ghost=ghost is not None)
    if draft:
        model.vis.quality.offsamples = 0
    data = mujoco.MjData(model)
    main, shadow = _qpos_index(model), (_qpos_index(model, _PREFIX) if ghost is not None else {})
    times = frame_times(traj, fps, duration)

    def at(tr: Trajectory) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return (np.interp(times, tr.t, tr.x), np.interp(times, tr.t, tr.theta), np.interp(times, tr.t, tr.phi))

    xs, ths, phs = at(traj)
    gx, gth, gph = at(ghost) if ghost is not None else (None, None, None)

    ctx = _gl_context(width, height)
    con = None
    try:
        con = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_100)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, con)
        scene = mujoco.MjvScene(model, maxgeom=200)
        opt, pert, cam = mujoco.MjvOption(), mujoco.MjvPerturb(), mujoco.MjvCamera()
        cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        cam.azimuth, cam.elevation, cam.distance = -90.0, -4.0, float(distance)  # along -y: +x to the left
        viewport = mujoco.MjrRect(0, 0, width, height)
        frames = []
        for k, t in enumerate(times):
            _pose(data.qpos, main, float(xs[k]), float(ths[k]), float(phs[k]))
            centre = float(xs[k])
            if ghost is not None:
                _pose(data.qpos, shadow, float(gx[k]), float(gth[k]), float(gph[k]))
                centre = 0.5 * (centre + float(gx[k]))
            mujoco.mj_kinematics(model, data)
            cam.lookat[:] = (centre, 0.0, params.plant.rw + 0.2)
            mujoco.mjv_updateScene(model, data, opt, pert, cam, mujoco.mjtCatBit.mjCAT_ALL, scene)
            if draft:
                scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
                scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
            mujoco.mjr_render(viewport, scene, con)
            if label:
                who = traj.simulator or "trajectory"
                if ghost is not None:
                    who += f"  (ghost: {ghost.simulator or 'ghost'})"
                mujoco.mjr_overlay(mujoco.mjtFont.mjFONT_NORMAL, mujoco.mjtGridPos.mjGRID_TOPLEFT, viewport,
                                   f"t = {t:.2f} s", who, con)
            rgb = np.empty((height, width, 3), dtype=np.uint8)
            mujoco.mjr_readPixels(rgb, None, viewport, con)
            frames.append(np.flipud(rgb).copy())
        return frames
    finally:
        if con is not None:
            con.free()
        ctx.free()


def _write_mp4(frames: Sequence[np.ndarray], path: Path, fps: float) -> None:
    import imageio_ffmpeg

    height, width = frames[0].shape[:2]
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.tmp{path.suffix}")
    try:
        writer = imageio_ffmpeg.write_frames(str(tmp), (width, height), fps=fps, codec="libx264", quality=7,
                                             pix_fmt_out="yuv420p", macro_block_size=2, ffmpeg_log_level="error")
        writer.send(None)
        for frame in frames:
            writer.send(np.ascontiguousarray(frame))
        writer.close()
        os.chmod(tmp, 0o666 & ~atomic.umask())
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def _write_gif(frames: Sequence[np.ndarray], path: Path, fps: float) -> None:
    import io

    from PIL import Image

    images = [Image.fromarray(f).convert("P", palette=Image.Palette.ADAPTIVE, colors=128) for f in frames]
    buf = io.BytesIO()
    images[0].save(buf, format="GIF", save_all=True, append_images=images[1:], duration=round(1000 / fps), loop=0,
                   disposal=1)
    atomic.write_bytes(path, buf.getvalue())


def _still(traj: Trajectory, ghost: Trajectory | None, fps: float, n: int) -> int:
    """The frame to show as a still: where the pitch of the two differs most (with a ghost), else the middle."""
    if ghost is None or n < 2:
        return n // 2
    times = np.arange(n) / float(fps)
    gap = np.abs(np.interp(times, traj.t, traj.phi) - np.interp(times, ghost.t, ghost.phi))
    return int(np.argmax(gap))


def _write_png(frame: np.ndarray, path: Path) -> None:
    import io

    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(frame).save(buf, format="PNG", optimize=True)
    atomic.write_bytes(path, buf.getvalue())


def render_video(traj: Trajectory, params: Params, path: str | os.PathLike, *, ghost: Trajectory | None = None,
                 fps: float = DEFAULT_FPS, size: tuple[int, int] = DEFAULT_SIZE, duration: float | None = None,
                 quiet: bool = False, draft: bool = False, poster: str | os.PathLike | None = None) -> Path | None:
    """Render ``traj`` (any simulator's) to ``path`` (``.mp4`` or ``.gif``), ``ghost`` drawn translucent beside it;
    the path, or None with a one-line note on stderr (unless ``quiet``) when there is no OpenGL context or no writer
    for the format. One frame per ``1/fps`` s of the run (real time), ``size`` = (width, height) in pixels;
    ``duration`` [s] shows only the start of the run; ``draft``: see :func:`render_frames`; ``poster``: also write
    one frame (the one where the two differ most, with a ghost; else the middle one) as a PNG there, for a still.
    A suffix other than ``.mp4`` / ``.gif`` is a ``ValueError``."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in FORMATS:
        raise ValueError(f"{path}: unknown video format {path.suffix!r} (expected one of: {', '.join(FORMATS)})")
    if not (fps > 0 and size[0] > 0 and size[1] > 0):
        raise ValueError(f"fps and size must be positive, got fps={fps!r}, size={size!r}")
    if suffix == ".mp4" and (size[0] % 2 or size[1] % 2):
        raise ValueError(f"an H.264 video needs an even width and height, got {size[0]}x{size[1]}")
    try:
        _writer(suffix)
        frames = render_frames(traj, params, ghost=ghost, fps=fps, size=size, duration=duration, draft=draft)
        path.parent.mkdir(parents=True, exist_ok=True)
        (_write_mp4 if suffix == ".mp4" else _write_gif)(frames, path, fps)
        if poster is not None:
            _write_png(frames[_still(traj, ghost, fps, len(frames))], Path(poster))
    except RenderUnavailable as exc:
        if not quiet:
            print(f"animate: note: {exc}: {path} not written", file=sys.stderr)
        return None
    return path


# --- the report's videos ------------------------------------------------------------------------------------
#: The report's video: small, fast to render in a software GL (about 100 frames), and a few hundred kB at most, so
#: that it is embedded in report.html.
REPORT_SIZE = (384, 288)
REPORT_FPS = 20
#: The headline pair: the free-wheel fall of Fig. 7, where the published equations (``paper``) and the rigid body
#: (the reference, and every rigid-body engine with it) part by tens of degrees: the suite's headline finding.
HEADLINE_SCENARIO, HEADLINE_GHOST = "fig7-open-loop", "paper"
#: An UNEXPECTED flagged pair gets a video too when its pitch differs by at least this [deg] (less cannot be seen
#: at the report's size), the largest first, at most :data:`MAX_UNEXPECTED` of them (each costs about a second).
VISIBLE_DEG = 2.0
MAX_UNEXPECTED = 2


@dataclass(frozen=True)
class Clip:
    """One video of the report: ``simulator``'s run of ``scenario`` drawn solid, ``ghost``'s translucent beside it."""

    scenario: str
    simulator: str
    ghost: str
    why: str

    @property
    def file(self) -> str:
        return self.named(".mp4")

    def named(self, suffix: str) -> str:
        """The clip's file name with ``suffix`` (``.mp4`` or ``.gif``)."""
        return f"{self.scenario}--{self.simulator}-vs-{self.ghost}{suffix}"


def report_clips(comparison: Any) -> list[Clip]:
    """The videos the report shows: the headline pair (Fig. 7's fall, the reference solid and the published model
    ghosted, when both ran), then the UNEXPECTED flagged pairs whose pitch differs visibly (:data:`VISIBLE_DEG`), the
    largest first, at most :data:`MAX_UNEXPECTED`, each drawn solid with the reference ghosted."""
    ref = comparison.reference
    ran = {(r.scenario, r.simulator): r for r in comparison.results if r.trajectory is not None}
    clips = []
    sc = HEADLINE_SCENARIO
    ghost = HEADLINE_GHOST if ref != HEADLINE_GHOST else "lagrange"
    if sc in comparison.references and (sc, ghost) in ran and ghost != ref:
        clips.append(Clip(sc, ref, ghost, f"the headline finding: on the free-wheel fall of Fig. 7 the published "
                          f"equations (`{ghost}`, translucent blue) leave the rigid body (the reference `{ref}`, solid) "
                          "within half a second"))
    unexpected = sorted((r for r in ran.values() if r.verdict == "flagged" and not r.as_expected
                         and r.simulator != ref and (r.metrics.get("max_abs_phi_err_deg") or 0.0) >= VISIBLE_DEG),
                        key=lambda r: -(r.metrics.get("max_abs_phi_err_deg") or 0.0))
    for r in unexpected[:MAX_UNEXPECTED]:
        clips.append(Clip(r.scenario, r.simulator, ref, f"UNEXPECTED: `{r.simulator}` (solid) on `{r.scenario}` is "
                          f"flagged, {r.metrics['max_abs_phi_err_deg']:.2g}° from the reference `{ref}` (translucent "
                          "blue)"))
    return clips


class VideoSection:
    """The report's videos (:class:`unicycle_xval.judge.results.Section`, near the top; ``summary.json`` key
    ``videos``): rendered when the report is written, each an MP4 in ``figures/`` embedded in report.html (a data
    URI) with a still beside it. ``enabled=False`` (``--no-video``) renders none; with no OpenGL context or no MP4
    writer, one note on stderr and the report says why, never a failure."""

    key = "videos"
    placement = "top"

    def __init__(self, comparison: Any, clips: Sequence[Clip] | None = None, *, enabled: bool = True,
                 size: tuple[int, int] = REPORT_SIZE, fps: float = REPORT_FPS, prog: str = "animate"):
        self.comparison = comparison
        self.clips = list(report_clips(comparison) if clips is None else clips)
        self.enabled, self.size, self.fps, self.prog = enabled, size, fps, prog
        self.written: dict[str, bool] = {}
        self.note: str | None = None if enabled else "skipped (--no-video)"
        self.suffix = ".mp4"  # or ".gif" through Pillow where imageio-ffmpeg is not installed (blocks() decides)

    def _trajectory(self, scenario: str, name: str) -> Trajectory | None:
        if name == self.comparison.reference:
            return self.comparison.references.get(scenario)
        return next((r.trajectory for r in self.comparison.results
                     if r.scenario == scenario and r.simulator == name), None)

    def to_json(self) -> dict[str, Any]:
        return {"clips": [{"scenario": c.scenario, "simulator": c.simulator, "ghost": c.ghost, "why": c.why,
                           "file": f"figures/{c.named(self.suffix)}",
                           "written": self.written.get(c.named(self.suffix), False)}
                          for c in self.clips], "note": self.note}

    def blocks(self, folder: Path) -> list[Any]:
        from .document import Heading, Text, Video

        if not self.clips:
            return []
        blocks: list[Any] = [Heading("Video")]
        if not self.enabled:
            return blocks + [Text("Not rendered: the run was given `--no-video`.")]
        why = available("mp4")
        if why is not None and available("gif") is None:  # no ffmpeg: an animated GIF through Pillow instead
            self.suffix, why = ".gif", None
        if why is not None:
            self.note = why
            print(f"{self.prog}: note: no video ({why}); the report has none", file=sys.stderr)
            return blocks + [Text(f"Not rendered: {why}.")]
        blocks.append(Text("Rendered with MuJoCo's offscreen renderer from the trajectories of the run (posed, not "
                           "simulated again), in real time; the camera looks along -y at the axle and follows it, "
                           "so +x is to the left and positive pitch anticlockwise, as in the paper's Figure 4."))
        params = self.comparison.params
        for clip in self.clips:
            solid, ghost = self._trajectory(clip.scenario, clip.simulator), self._trajectory(clip.scenario, clip.ghost)
            if solid is None or ghost is None:
                continue
            sc = self.comparison.scenarios.get(clip.scenario)
            own = sc.params_for(params) if sc is not None and hasattr(sc, "params_for") else params
            name = clip.named(self.suffix)
            path, still = Path(folder) / name, Path(folder) / (Path(name).stem + ".png")
            try:
                done = render_video(solid, own, path, ghost=ghost, fps=self.fps, size=self.size, draft=True,
                                    poster=still, quiet=True)
            except Exception as exc:  # noqa: BLE001 - a video is never worth failing the report for
                done, self.note = None, _one_line(exc)
            if done is None:
                self.note = self.note or "the renderer gave no video"
                print(f"{self.prog}: note: no video of {clip.scenario} ({self.note}); the report has none",
                      file=sys.stderr)
                blocks.append(Text(f"No video of `{clip.scenario}`: {self.note}."))
                continue
            self.written[name] = True
            blocks.append(Video(path, f"{clip.scenario}: {clip.why}", still if still.exists() else None))
        return blocks
