"""Off-screen video of finished runs: EGL frames at the video rate, H.264 mp4, streamed.

Robot positions go into a visual copy of the scene; the floor texture carries everything that is
drawn on the ground: the heat-map (model, target or truth at that instant), the recent samples
and the trails, painted with numpy. So a frame is one scene update, one texture upload and one
render, and the encoder runs in its own thread (and ffmpeg in its own process) while the next
frame renders. Several results render side by side on one clock.
"""

from __future__ import annotations

import os
import queue
import threading
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from ..colors import SAMPLE, robot_color
from ..problem import Problem
from ..record import atomic
from ..sim import Result

EGL_PACKAGES = "libegl1 libegl-mesa0 libgl1-mesa-dri"
EGL_HINT = (f"off-screen rendering needs EGL (MUJOCO_GL=egl): install the Debian packages "
            f"{EGL_PACKAGES} (apt-get install {EGL_PACKAGES}), or pass --no-video")


class RenderError(RuntimeError):
    """No working OpenGL context for off-screen rendering."""


def probe() -> str | None:
    """None if an off-screen GL context can be made here, else why not (one line)."""
    try:
        import mujoco

        ctx = mujoco.GLContext(16, 16)
        ctx.make_current()
        ctx.free()
    except Exception as e:  # noqa: BLE001 - any failure means no rendering here
        return f"{type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''}"
    return None


def _colormap(name: str = "viridis") -> np.ndarray:
    from matplotlib import colormaps

    return (colormaps[name](np.linspace(0, 1, 256))[:, :3] * 255).astype(np.uint8)


class Renderer:
    """Top-down frames of the scene; the floor texture is set per frame with `floor`."""

    def __init__(self, s):
        import mujoco

        from .. import scene

        if os.environ.get("MUJOCO_GL", "egl") == "egl" and (why := probe()) is not None:
            raise RenderError(f"{EGL_HINT} ({why})")
        self.mj, self.s = mujoco, s
        self.model = scene.build_model(s)
        self.data = mujoco.MjData(self.model)
        self.qadr, _, _ = scene.robot_indices(self.model, s.team.n_robots)
        w, h = s.video.width, s.video.height
        self.ctx = mujoco.GLContext(w, h)
        self.ctx.make_current()
        self.con = mujoco.MjrContext(self.model, mujoco.mjtFontScale.mjFONTSCALE_100)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self.con)
        self.scn = mujoco.MjvScene(self.model, maxgeom=100 + 10 * s.team.n_robots)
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

    def floor(self, rgb: np.ndarray) -> None:
        """Upload the floor texture (n, n, 3) uint8; row 0 is the far edge y = Ly."""
        self.tex[:] = rgb
        self.mj.mjr_uploadTexture(self.model, self.con, self.texid)

    def bare(self) -> np.ndarray:
        """Scene update, render and read-back alone: the renderer's own speed."""
        mj = self.mj
        mj.mjv_updateScene(self.model, self.data, self.opt, None, self.cam,
                           mj.mjtCatBit.mjCAT_ALL, self.scn)
        mj.mjr_render(self.rect, self.scn, self.con)
        mj.mjr_readPixels(self.pixels, None, self.rect, self.con)
        return self.pixels

    def frame(self, x: np.ndarray, text: str = "") -> np.ndarray:
        """Render robots at x (N, 2); returns (H, W, 3) uint8, top row first."""
        mj = self.mj
        self.data.qpos[self.qadr] = x
        mj.mj_kinematics(self.model, self.data)
        mj.mj_camlight(self.model, self.data)  # the fixed camera's pose
        mj.mjv_updateScene(self.model, self.data, self.opt, None, self.cam,
                           mj.mjtCatBit.mjCAT_ALL, self.scn)
        mj.mjr_render(self.rect, self.scn, self.con)
        if text:
            mj.mjr_overlay(mj.mjtFont.mjFONT_NORMAL, mj.mjtGridPos.mjGRID_TOPLEFT, self.rect,
                           text, "", self.con)
        mj.mjr_readPixels(self.pixels, None, self.rect, self.con)
        return self.pixels[::-1].copy()

    def close(self) -> None:
        self.con.free()
        self.ctx.free()


class Floor:
    """The floor texture of one result over time: heat-map, samples, trails."""

    def __init__(self, p: Problem, r: Result, floor: str):
        s = p.scenario
        self.p, self.r, self.kind = p, r, floor
        self.n = s.video.texture
        self.texels, self.rbf = p.texels(self.n)
        self.rule = p.method(r.method, self.texels)
        self.lut = _colormap()
        self.scale = np.array([self.n / s.domain.size[0], self.n / s.domain.size[1]])
        self.colors = [(robot_color(i) * 255).astype(np.uint8) for i in range(s.team.n_robots)]
        self._k, self._base = -1, None

    def heat(self, k: int, t: float) -> np.ndarray:
        """The heat-map on the texel grid in [0, 1]."""
        if self.kind == "truth":
            return self.p.truth.on_grid(self.texels, t) / self.p.phi_max
        phi_hat = self.rbf.evaluate(self.r.a_hat[k]).mean(axis=0)
        if self.kind == "model":
            return phi_hat / self.p.phi_max
        mu = self.rule.density(phi_hat[None])[0]
        return mu / mu.max()

    def _paint(self, rgb: np.ndarray, pts: np.ndarray, color, size: int) -> None:
        n = self.n
        ij = np.floor(pts * self.scale).astype(int)
        col, row = ij[:, 0], n - 1 - ij[:, 1]
        for dx in range(size):
            for dy in range(size):
                rgb[np.clip(row - dy, 0, n - 1), np.clip(col + dx, 0, n - 1)] = color

    def texture(self, j: int, k: int, t: float) -> np.ndarray:
        """(n, n, 3) uint8 at control tick j and sample k."""
        s = self.p.scenario
        if k != self._k or (self.kind == "truth" and self.p.truth.moving):
            idx = np.clip(self.heat(k, t) * 255, 0, 255).astype(np.uint8)
            self._base, self._k = np.take(self.lut, idx.T[::-1], axis=0), k
        rgb = self._base.copy()
        k0 = max(0, k - round(s.video.trail * s.rates.sample_rate))
        samples = (SAMPLE * 255).astype(np.uint8)
        self._paint(rgb, self.r.samples[k0: k + 1].reshape(-1, 2), samples, 2)
        j0 = max(0, j - round(s.video.trail / s.rates.control_dt))
        path = self.r.positions[j0: j + 1]  # (L, N, 2): trails, drawn over the samples
        mid = 0.5 * (path[1:] + path[:-1])  # midpoints keep fast paths continuous
        for i, c in enumerate(self.colors):
            self._paint(rgb, np.concatenate([path[:, i], mid[:, i]]), c, 2)
        return rgb


class Encoder:
    """H.264 mp4 written from a thread: `put` hands a frame over and returns at once."""

    def __init__(self, path: Path, fps: float):
        import imageio.v2 as imageio

        self.writer = imageio.get_writer(path, format="FFMPEG", fps=fps, codec="libx264",
                                         pixelformat="yuv420p", macro_block_size=16,
                                         ffmpeg_log_level="error",
                                         output_params=["-preset", "veryfast"])
        self.q: queue.Queue = queue.Queue(maxsize=8)
        self.error: BaseException | None = None
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self) -> None:
        try:
            while (frame := self.q.get()) is not None:
                self.writer.append_data(frame)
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
        self.writer.close()
        if self.error is not None:
            raise self.error


def frame_times(s) -> np.ndarray:
    return np.arange(0.0, s.duration + 1e-9, s.video.speed / s.video.fps)


def write_video(p: Problem, results: Sequence[Result], path: Path, floor: str | None = None,
                progress: Callable[[float], None] | None = None) -> int:
    """Render one result, or several side by side on one clock, to an H.264 mp4 at `path`;
    returns the frame count. `floor` overrides the scenario's `video.floor`."""
    s = p.scenario
    floors = [Floor(p, r, floor or s.video.floor) for r in results]
    times = frame_times(s)
    dt, every = s.rates.control_dt, s.ticks_per_sample
    r = Renderer(s)
    try:
        with atomic(Path(path)) as tmp:
            enc = Encoder(tmp, s.video.fps)
            try:
                for f, t in enumerate(times):
                    j = min(round(t / dt), s.n_ticks)
                    k = j // every
                    panels = []
                    for fl in floors:
                        r.floor(fl.texture(j, k, t))
                        text = (f"{fl.r.method}   t = {t:5.1f} s   NRMSE = "
                                f"{fl.r.metrics['nrmse'][k]:.3f}")
                        panels.append(r.frame(fl.r.positions[j], text))
                    enc.put(panels[0] if len(panels) == 1 else np.hstack(panels))
                    if progress is not None:
                        progress((f + 1) / len(times))
            finally:
                enc.close()
    finally:
        r.close()
    return len(times)
