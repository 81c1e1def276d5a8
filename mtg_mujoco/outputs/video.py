"""Off-screen video of finished runs: EGL frames at the video rate, H.264 mp4, streamed.

Robot positions go into a visual copy of the scene and the ground's texture shows the heat-map
(model, target or truth at that instant); the texture is uploaded only when its colours change
visibly. Samples and trails are painted onto the rendered pixels with numpy (the top camera maps
the ground affinely onto the image, and the robots' discs are left unpainted), so a frame costs
one scene update, one render and one read-back, and the encoder runs in its own thread (ffmpeg
in its own process) while the next frame renders. Several results render side by side on one
clock.
"""

from __future__ import annotations

import math
import queue
import threading
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from ..colors import SAMPLE, robot_color
from ..core import bodies
from ..core.model import innovations, owners
from ..core.sensor import Sample
from ..problem import Problem
from ..record import atomic
from ..result import Result

EGL_PACKAGES = "libegl1 libegl-mesa0 libgl1-mesa-dri"
EGL_HINT = (f"off-screen rendering needs EGL (MUJOCO_GL=egl): install the Debian packages "
            f"{EGL_PACKAGES} (apt-get install {EGL_PACKAGES}), or pass --no-video")
SAMPLE_RGB = (SAMPLE * 255).astype(np.uint8)
WALL_RGB = (60, 60, 66)  # the heat-map under walls (the walls themselves are geoms)
TOLERANCE = 2  # colour levels of 255: a heat-map that changed less is not uploaded again


class RenderError(RuntimeError):
    """No working OpenGL context for off-screen rendering."""


def probe() -> str | None:
    """None if an off-screen GL context can be made here, else why not (one line)."""
    from .. import gl

    mujoco = gl.mujoco()
    if gl.GL_ERROR is not None:
        return gl.GL_ERROR
    # A context, and MuJoCo's renderer on it (a context without GL fails only there); glfw
    # reports a missing display as warnings as well, which the one-line answer replaces, and a
    # half-made context complains as it is collected, which is silenced here too.
    import gc
    import sys
    import warnings

    hook, sys.unraisablehook = sys.unraisablehook, lambda unraisable: None
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            ctx = mujoco.GLContext(16, 16)
            ctx.make_current()
            model = mujoco.MjModel.from_xml_string("<mujoco><visual><global offwidth='16' "
                                                   "offheight='16'/></visual></mujoco>")
            mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_100).free()
            ctx.free()
    except Exception as e:  # noqa: BLE001 - any failure means no rendering here
        return f"{type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''}"
    finally:
        gc.collect()
        sys.unraisablehook = hook
    return None


def _colormap(name: str = "viridis") -> np.ndarray:
    from matplotlib import colormaps

    return (colormaps[name](np.linspace(0, 1, 256))[:, :3] * 255).astype(np.uint8)


class Renderer:
    """Top-down frames of the problem's scene, its robots drawn by their body; the ground's
    texture is set per frame with `ground`."""

    def __init__(self, p: Problem):
        import os

        from .. import scene
        from ..gl import mujoco as load

        mujoco = load()

        if os.environ.get("MUJOCO_GL", "egl") == "egl" and (why := probe()) is not None:
            raise RenderError(f"{EGL_HINT} ({why})")
        s = p.scenario
        self.mj, self.p, self.s = mujoco, p, s
        self.model = scene.build_model(p)
        self.data = mujoco.MjData(self.model)
        self.driver = p.body.driver(self.model)
        w, h = s.video.width, s.video.height
        self.ctx = mujoco.GLContext(w, h)
        self.ctx.make_current()
        self.con = mujoco.MjrContext(self.model, mujoco.mjtFontScale.mjFONTSCALE_100)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self.con)
        # every geom of the scene (walls, each robot's parts) and the overlays' own
        self.scn = mujoco.MjvScene(self.model, maxgeom=self.model.ngeom + 100 + 10 * p.n_robots)
        self.scn.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = s.video.shadows
        self.scn.flags[mujoco.mjtRndFlag.mjRND_SKYBOX] = False
        self.cam = mujoco.MjvCamera()
        self.cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self.cam.fixedcamid = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_CAMERA, "top")
        self.opt = mujoco.MjvOption()
        self.rect = mujoco.MjrRect(0, 0, w, h)
        self.pixels = np.empty((h, w, 3), np.uint8)
        self.texid = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_TEXTURE, "heatmap")
        n = s.video.texture
        adr = self.model.tex_adr[self.texid]
        self.tex = self.model.tex_data[adr: adr + n * n * 3].reshape(n, n, 3)
        cam = self.cam.fixedcamid
        # Pinhole looking straight down: ground point (x, y) -> pixel (col, row), row 0 on top.
        self.px_per_m = 0.5 * h / math.tan(math.radians(self.model.cam_fovy[cam] / 2))
        self.cam_pos = self.model.cam_pos[cam].copy()  # a child of the world body
        self.radius_px = self.px_per_m * p.radius / (self.cam_pos[2] - p.radius)
        self._sub = self._base_level()
        self.discs = Discs(self.radius_px)

    def project(self, points: np.ndarray, z: np.ndarray | float = 0.0) -> np.ndarray:
        """Pixel (col, row) of points (P, 2) in m at heights z (P,) or one height (the
        ground's 0) -> (P, 2) float: the nearer the camera, the farther from the image's
        centre."""
        f = self.px_per_m / (self.cam_pos[2] - np.asarray(z, float))  # scalar, or (P,)
        w, h = self.rect.width, self.rect.height
        return np.c_[0.5 * w + f * (points[:, 0] - self.cam_pos[0]) - 0.5,
                     0.5 * h - f * (points[:, 1] - self.cam_pos[1]) - 0.5]

    def ground(self, rgb: np.ndarray) -> None:
        """Upload the ground's texture (n, n, 3) uint8; row 0 is the far edge y = Ly.

        Where the ground is magnified (fewer texels than pixels across it, as at the default
        sizes) GL samples only the base level, so that level alone is replaced
        (glTexSubImage2D, ~30 us, against ~0.8 ms for mjr_uploadTexture, which re-sends it all).
        """
        self.tex[:] = rgb
        if self._sub is not None:
            try:
                self._sub(rgb)
                return
            except Exception:  # noqa: BLE001 - no direct GL access here: MuJoCo's own upload
                self._sub = None
        self.mj.mjr_uploadTexture(self.model, self.con, self.texid)

    def _base_level(self):
        """A function that replaces the texture's base level, or None where that is not exact
        (a minified ground samples the mipmaps) or not possible (no PyOpenGL)."""
        n = self.s.video.texture
        ground_px = self.px_per_m / self.cam_pos[2] * min(self.p.size)
        if n > ground_px:
            return None
        try:
            from OpenGL import GL
        except ImportError:
            return None
        gid = int(self.con.texture[self.texid])

        def sub(rgb: np.ndarray) -> None:
            GL.glBindTexture(GL.GL_TEXTURE_2D, gid)
            GL.glPixelStorei(GL.GL_UNPACK_ALIGNMENT, 1)
            GL.glTexSubImage2D(GL.GL_TEXTURE_2D, 0, 0, 0, n, n, GL.GL_RGB, GL.GL_UNSIGNED_BYTE,
                               np.ascontiguousarray(rgb))
        return sub

    def _render(self, x: np.ndarray) -> None:
        mj = self.mj
        self.driver.place(self.data, x)
        mj.mj_kinematics(self.model, self.data)
        mj.mj_camlight(self.model, self.data)  # the fixed camera's pose
        mj.mjv_updateScene(self.model, self.data, self.opt, None, self.cam,
                           mj.mjtCatBit.mjCAT_ALL, self.scn)
        mj.mjr_render(self.rect, self.scn, self.con)

    def bare(self, x: np.ndarray) -> np.ndarray:
        """Robots at x (N, 2), scene update, render and read-back alone: the renderer's own
        speed, against which the video pipeline is measured."""
        self._render(x)
        self.mj.mjr_readPixels(self.pixels, None, self.rect, self.con)
        return self.pixels

    def frame(self, x: np.ndarray, text: str = "") -> np.ndarray:
        """Render robots at poses x (N, 2), or (N, P) with headings and attitudes (the body's
        poses), with a text overlay; returns (H, W, 3) uint8, top row first."""
        mj = self.mj
        self._render(x)
        if text:
            mj.mjr_overlay(mj.mjtFont.mjFONT_NORMAL, mj.mjtGridPos.mjGRID_TOPLEFT, self.rect,
                           text, "", self.con)
        mj.mjr_readPixels(self.pixels, None, self.rect, self.con)
        return self.pixels[::-1].copy()

    def close(self) -> None:
        self.con.free()
        self.ctx.free()


def trail_length(s) -> float:
    """`video.trail`, but at most 240 / N s for teams of more than 8: 64 robots' 30 s trails
    cover the ground."""
    N = s.team.n_robots
    return s.video.trail if N <= 8 else min(s.video.trail, 240.0 / N)


class Heatmap:
    """What one result shows on the ground over time: the heat-map (of `kind`: model, target or
    truth), its samples and trails."""

    def __init__(self, p: Problem, r: Result, kind: str):
        s = p.scenario
        self.p, self.r, self.kind = p, r, kind
        self.texels, self.rbf = p.texels(s.video.texture)
        self.free = p.free_on(self.texels)  # walls shown dark (None: no walls)
        self.rule = p.method(r.method, (self.texels, self.rbf))
        self._measured = -1  # the last sample the rule has seen
        self.lut = _colormap()
        self.colors = np.array([robot_color(i) * 255 for i in range(s.team.n_robots)], np.uint8)
        self.shown: np.ndarray | None = None  # colour indices of the texture last uploaded
        self._px = None  # positions and samples in pixels, once projected
        self._k = -1  # the sample whose heat-map was last looked at

    def heat(self, k: int, t: float) -> np.ndarray:
        """The heat-map on the texel grid in [0, 1]."""
        if self.kind == "truth":
            return self.p.truth.on_grid(self.texels, t) / self.p.phi_max
        phi_hat = self.rbf.evaluate(self.r.a_hat[k]).mean(axis=0)
        if self.kind == "model":
            return phi_hat / self.p.phi_max
        if k < self._measured:  # back in time: a fresh rule sees the samples again
            self.rule, self._measured = self.p.method(self.r.method, (self.texels, self.rbf)), -1
        r, rbf = self.r, self.p.rbf
        owner = owners(len(r.samples[0]), r.a_hat.shape[1])
        for q in range(self._measured + 1, k + 1):
            x, phi = r.samples[q], r.values[q]
            K = rbf.features(x)
            self.rule.measure(Sample(r.t_s[q], x, phi, K,
                                     innovations(rbf, r.a_hat[q], owner, x, phi, K)))
        self._measured = k
        mu = self.rule.density(phi_hat[None])[0]
        return mu / mu.max()

    def texture(self, k: int, t: float, force: bool = False) -> np.ndarray | None:
        """The ground's texture (n, n, 3) uint8 (row 0 the far edge y = Ly) if it changed visibly
        since the last one returned (or `force`), else None."""
        still = self.kind != "truth" or not self.p.truth.moving  # changes with k alone
        if not force and still and k == self._k:
            return None
        self._k = k
        idx = np.clip(self.heat(k, t) * 255, 0, 255).astype(np.uint8)
        if not force and self.shown is not None and \
                np.abs(idx.astype(np.int16) - self.shown).max() <= TOLERANCE:
            return None
        self.shown = idx
        rgb = np.take(self.lut, idx, axis=0)
        if self.free is not None:
            rgb[~self.free] = WALL_RGB
        return rgb.transpose(1, 0, 2)[::-1]

    def marks(self, j: int, k: int, project) -> list[tuple[np.ndarray, np.ndarray, int]]:
        """(pixels (P, 2) as (col, row), colours (P, 3), dot size) to paint at tick j, in order:
        the recent samples, then each robot's trail (narrower, so that samples show beside).
        Every position is projected once, on the first call."""
        s, r = self.p.scenario, self.r
        if self._px is None:  # trails where the bodies are (a quadrotor's at its altitude)
            ticks = project(r.positions.reshape(-1, 2), heights(self.p, r)).reshape(
                r.positions.shape)
            mid = 0.5 * (ticks[1:] + ticks[:-1])  # midpoints keep fast paths continuous
            z = heights(self.p, r)  # a sample is taken where its body is, aloft or not
            z = z if np.isscalar(z) else z.reshape(r.positions.shape[:2])[
                ::s.ticks_per_sample][: len(r.samples)].ravel()
            self._px = (ticks, mid, project(r.samples.reshape(-1, 2), z).reshape(
                r.samples.shape))
        ticks, mid, samples = self._px
        trail = trail_length(s)
        k0 = max(0, k - round(trail * s.rates.sample_rate))
        j0 = max(0, j - round(trail / s.rates.control_dt))
        dots = samples[k0: k + 1].reshape(-1, 2)
        trails = np.concatenate([ticks[j0: j + 1], mid[j0: j]])  # (L, N, 2)
        return [(dots, np.broadcast_to(SAMPLE_RGB, dots.shape[:1] + (3,)), 4),
                (trails.reshape(-1, 2),
                 np.broadcast_to(self.colors, trails.shape[:2] + (3,)).reshape(-1, 3), 2)]


def heights(p: Problem, r: Result, j: int | None = None) -> np.ndarray | float:
    """The bodies' heights at every tick, flattened ((n + 1) N,), or at tick j (N,): a
    flying body's recorded z, 0 for those on the ground."""
    if r.poses is None or "z" not in p.body.pose:
        return 0.0
    z = r.poses[..., p.body.pose.index("z")]
    return z.ravel() if j is None else z[j]


HEADING_RGB = np.array([255, 255, 255], np.uint8)
CRASH_RGB = np.array([255, 64, 64], np.uint8)
ARM_RGB = np.array([220, 220, 220], np.uint8)
ARM_PX = 8.0  # the least a quadrotor's arm is drawn [px]: its 0.2 m are 4-5 px at 640 x 480
def body_marks(p: Problem, pose: np.ndarray, centres: np.ndarray, radius_px: float,
               down: np.ndarray | None = None) -> list[tuple[np.ndarray, np.ndarray, int]]:
    """What the rendered bodies are too small to show at a video's size, as white strokes from
    each body's centre: a unicycle's heading (at least 10 px long), a quadrotor's tilt (toward
    where its thrust leans, 40 px at 90 degrees: 23 px at its 35 degree limit) and its four
    arms (grey, at its yaw, at least ARM_PX long); and a red cross on each robot that has
    crashed (`down` (N,) bools: the run's record of its crashes)."""
    names, out = p.body.pose, []
    if "theta" in names:
        angle = pose[:, names.index("theta")]
        length = np.full(len(pose), max(10.0, 2.5 * radius_px))
    elif "qw" in names:
        w, x, y, z = pose[:, names.index("qw"): names.index("qw") + 4].T
        lean = np.stack([2 * (x * z + w * y), 2 * (y * z - w * x)], axis=1)  # b_3's x, y
        angle, length = np.arctan2(lean[:, 1], lean[:, 0]), 40.0 * np.hypot(*lean.T)
    else:
        return out
    s = np.linspace(0.3, 1.0, 12)[:, None, None] * length[None, :, None]  # (S, N, 1)
    d = np.stack([np.cos(angle), -np.sin(angle)], axis=1)  # (col, row): rows grow down
    stroke = (centres[None] + s * d[None]).reshape(-1, 2)
    out.append((stroke, np.broadcast_to(HEADING_RGB, stroke.shape[:1] + (3,)), 2))
    if "qw" in names:
        yaw = bodies.yaw(pose[:, names.index("qw"): names.index("qw") + 4])
        arm = max(ARM_PX, 0.8 * radius_px)  # the arms reach 0.8 of the radius
        s = np.linspace(0.25, 1.0, 6)[:, None, None, None] * arm  # (S, 1, 1, 1)
        a = yaw[None, :, None] + np.pi / 4 + np.arange(4)[None, None, :] * np.pi / 2
        d = np.stack([np.cos(a), -np.sin(a)], axis=-1)  # (1, N, 4, 2)
        arms = (centres[None, :, None] + s * d).reshape(-1, 2)
        out.insert(0, (arms, np.broadcast_to(ARM_RGB, arms.shape[:1] + (3,)), 1))
    if down is not None and down.any():
        a = np.linspace(-1.0, 1.0, 9)[:, None] * 1.5 * max(radius_px, 5.0)
        arms = np.concatenate([np.c_[a, a], np.c_[a, -a]])  # (18, 2)
        cross = (centres[down][:, None, :] + arms[None]).reshape(-1, 2)
        out.append((cross, np.broadcast_to(CRASH_RGB, cross.shape[:1] + (3,)), 3))
    return out


def paint(img: np.ndarray, px: np.ndarray, colors: np.ndarray, size: int) -> None:
    """size x size pixel dots centred at px (P, 2) (col, row) in `colors` (P, 3); later points
    over earlier ones."""
    h, w = img.shape[:2]
    c = np.clip(np.rint(px[:, 0] - 0.5 * (size - 1)).astype(np.intp), 0, w - size)
    r = np.clip(np.rint(px[:, 1] - 0.5 * (size - 1)).astype(np.intp), 0, h - size)
    offsets = (np.arange(size)[:, None] * w + np.arange(size)[None, :]).ravel()
    flat = img.reshape(-1, 3)
    flat[((r * w + c)[:, None] + offsets).ravel()] = np.repeat(colors, size * size, axis=0)


class Discs:
    """The robots' discs in a frame: kept before painting and put back after, so that marks
    on the ground never cover a robot."""

    def __init__(self, radius_px: float):
        self.half = int(np.ceil(radius_px)) + 1
        d = np.arange(-self.half, self.half + 1)
        self.mask = d[:, None] ** 2 + d[None, :] ** 2 <= (radius_px + 0.5) ** 2

    def _boxes(self, img: np.ndarray, robots_px: np.ndarray):
        h, w = img.shape[:2]
        n = 2 * self.half + 1
        for c, r in np.rint(robots_px).astype(int):
            r0, c0 = r - self.half, c - self.half
            if 0 <= r0 <= h - n and 0 <= c0 <= w - n:  # else: at the edge of the frame
                yield img[r0: r0 + n, c0: c0 + n]

    def keep(self, img: np.ndarray, robots_px: np.ndarray) -> list[np.ndarray]:
        return [box[self.mask] for box in self._boxes(img, robots_px)]

    def restore(self, img: np.ndarray, robots_px: np.ndarray, kept: list[np.ndarray]) -> None:
        for box, pixels in zip(self._boxes(img, robots_px), kept):
            box[self.mask] = pixels


class Encoder:
    """H.264 mp4 (yuv420p, x264 ultrafast) through imageio-ffmpeg's ffmpeg, fed from a thread:
    `put` hands a frame over and returns at once, and the pipe is written without copies."""

    def __init__(self, path: Path, fps: float):
        import subprocess

        import imageio_ffmpeg

        self.path, self.fps = path, fps
        self.proc: subprocess.Popen | None = None
        self.q: queue.Queue = queue.Queue(maxsize=8)
        self.error: BaseException | None = None
        self._popen, self._exe = subprocess.Popen, imageio_ffmpeg.get_ffmpeg_exe()
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _start(self, frame: np.ndarray) -> None:
        import subprocess

        h, w = frame.shape[:2]
        cmd = [self._exe, "-y", "-loglevel", "error", "-f", "rawvideo", "-pix_fmt", "rgb24",
               "-s", f"{w}x{h}", "-r", f"{self.fps:g}", "-i", "-", "-an", "-c:v", "libx264",
               "-preset", "ultrafast", "-pix_fmt", "yuv420p", "-f", "mp4", str(self.path)]
        self.proc = self._popen(cmd, stdin=subprocess.PIPE, stderr=subprocess.PIPE)

    def _run(self) -> None:
        try:
            while (frame := self.q.get()) is not None:
                if self.proc is None:
                    self._start(frame)
                self.proc.stdin.write(memoryview(np.ascontiguousarray(frame)).cast("B"))
        except BaseException as e:  # noqa: BLE001 - re-raised in the rendering thread
            self.error = e
            while self.q.get() is not None:  # drain, so that put never blocks forever
                pass

    def put(self, frame: np.ndarray) -> None:
        if self.error is not None:
            raise self.error
        self.q.put(frame)  # the encoder owns it now

    def close(self) -> None:
        self.q.put(None)
        self.thread.join()
        if self.proc is not None:
            self.proc.stdin.close()
            err = self.proc.stderr.read().decode(errors="replace").strip()
            if self.proc.wait() != 0 and self.error is None:
                self.error = RuntimeError(f"ffmpeg failed: {err.splitlines()[-1] if err else ''}")
        if self.error is not None:
            raise self.error


def frame_times(s) -> np.ndarray:
    return np.arange(0.0, s.duration + 1e-9, s.video.speed / s.video.fps)


def write_video(p: Problem, results: Sequence[Result], path: Path, heatmap: str | None = None,
                progress: Callable[[float], None] | None = None) -> int:
    """Render one result, or several side by side on one clock, to an H.264 mp4 at `path`;
    returns the frame count. `heatmap` overrides the scenario's `video.heatmap`."""
    s = p.scenario
    maps = [Heatmap(p, r, heatmap or s.video.heatmap) for r in results]
    times = frame_times(s)
    r = Renderer(p)
    try:
        with atomic(Path(path)) as tmp:
            enc = Encoder(tmp, s.video.fps)
            try:
                for f, t in enumerate(times):
                    enc.put(frame_at(r, maps, t, len(maps) > 1))
                    if progress is not None:
                        progress((f + 1) / len(times))
            finally:
                enc.close()
    finally:
        r.close()
    return len(times)


def frame_at(r: Renderer, maps: list[Heatmap], t: float, each: bool) -> np.ndarray:
    """One video frame at time t: a panel per result's heat-map, side by side."""
    s = r.s
    j = min(round(t / s.rates.control_dt), s.n_ticks)
    k = j // s.ticks_per_sample
    panels = []
    for fl in maps:
        tex = fl.texture(k, t, force=each)  # one texture serves all panels: upload each time
        if tex is not None:
            r.ground(tex)
        pose = fl.r.positions[j] if fl.r.poses is None else fl.r.poses[j]  # with headings
        img = r.frame(pose, f"{fl.r.method}   t = {t:5.1f} s   NRMSE = "
                            f"{fl.r.metrics['nrmse'][k]:.3f}")
        robots = r.project(pose[:, :2], heights(r.p, fl.r, j))  # where the bodies are drawn
        kept = r.discs.keep(img, robots)
        for px, colors, size in fl.marks(j, k, r.project):
            paint(img, px, colors, size)
        r.discs.restore(img, robots, kept)
        down = None if fl.r.crashed is None else fl.r.crashed <= fl.r.t[j]
        for px, colors, size in body_marks(r.p, pose, robots, r.radius_px, down):
            paint(img, px, colors, size)
        panels.append(img)
    return panels[0] if len(panels) == 1 else np.hstack(panels)
