"""Off-screen rendering of a finished run (SPEC 8): EGL frames at the video rate, H.264 mp4.

The video is made from a Result, after the simulation: positions go into a visual copy of the
scene, the floor texture shows the model (or target, or truth) at that instant, trails and
recent samples are drawn, and frames stream to ffmpeg one by one.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

import numpy as np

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
    """Top-down frames of the scene with a heat-map floor, trails and samples."""

    def __init__(self, s, model=None):
        import mujoco

        from . import scene

        if os.environ.get("MUJOCO_GL", "egl") == "egl" and (why := probe()) is not None:
            raise RenderError(f"{EGL_HINT} ({why})")
        self.mj, self.s = mujoco, s
        self.model = model if model is not None else scene.build_model(s)
        self.data = mujoco.MjData(self.model)
        self.qadr, _, _ = scene.robot_indices(self.model, s.team.n_robots)
        w, h = s.video.width, s.video.height
        self.ctx = mujoco.GLContext(w, h)
        self.ctx.make_current()
        self.con = mujoco.MjrContext(self.model, mujoco.mjtFontScale.mjFONTSCALE_100)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self.con)
        self.scn = mujoco.MjvScene(self.model, maxgeom=2000 + 200 * s.team.n_robots)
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
        self.lut = _colormap()
        self.colors = [np.array([*scene.robot_color(i), 1.0], np.float32)
                       for i in range(s.team.n_robots)]

    def floor(self, heat: np.ndarray, marks: np.ndarray | None = None) -> None:
        """Upload a heat-map (nx, ny) in [0, 1] on the texel grid, with sample marks (P, 2) in m."""
        idx = np.clip((heat * 255).astype(int), 0, 255)
        rgb = self.lut[idx.T[::-1]]  # (ny, nx, 3): texture row 0 is the floor's far edge y = Ly
        if marks is not None and len(marks):
            n = self.s.video.texture
            Lx, Ly = self.s.domain.size
            cx = np.clip((marks[:, 0] / Lx * n).astype(int), 0, n - 1)
            cy = np.clip(n - 1 - (marks[:, 1] / Ly * n).astype(int), 0, n - 1)
            for dx in (0, 1):
                for dy in (0, 1):
                    rgb[np.clip(cy - dy, 0, n - 1), np.clip(cx + dx, 0, n - 1)] = (255, 60, 60)
        self.tex[:] = rgb
        self.mj.mjr_uploadTexture(self.model, self.con, self.texid)

    def frame(self, x: np.ndarray, trails: np.ndarray | None = None, text: str = "") -> np.ndarray:
        """Render robots at x (N, 2) with trails (N, L, 2); returns (H, W, 3) uint8."""
        mj = self.mj
        self.data.qpos[self.qadr] = x
        mj.mj_kinematics(self.model, self.data)
        mj.mj_camlight(self.model, self.data)  # the fixed camera's pose
        mj.mjv_updateScene(self.model, self.data, self.opt, None, self.cam,
                           mj.mjtCatBit.mjCAT_ALL, self.scn)
        if trails is not None:
            self._trails(trails)
        mj.mjr_render(self.rect, self.scn, self.con)
        if text:
            mj.mjr_overlay(mj.mjtFont.mjFONT_NORMAL, mj.mjtGridPos.mjGRID_TOPLEFT, self.rect,
                           text, "", self.con)
        mj.mjr_readPixels(self.pixels, None, self.rect, self.con)
        return np.flipud(self.pixels)

    def _trails(self, trails: np.ndarray) -> None:
        mj, scn = self.mj, self.scn
        z = 0.02
        for i, path in enumerate(trails):
            rgba = self.colors[i]
            for p, q in zip(path[:-1], path[1:]):
                if scn.ngeom >= scn.maxgeom:
                    return
                g = scn.geoms[scn.ngeom]
                mj.mjv_initGeom(g, mj.mjtGeom.mjGEOM_LINE, np.zeros(3), np.zeros(3),
                                np.eye(3).ravel(), rgba)
                mj.mjv_connector(g, mj.mjtGeom.mjGEOM_LINE, 2.0, np.array([p[0], p[1], z]),
                                 np.array([q[0], q[1], z]))
                scn.ngeom += 1

    def close(self) -> None:
        self.con.free()
        self.ctx.free()


def write_video(result, path: Path, progress: Callable[[float], None] | None = None) -> int:
    """Render `result` to an H.264 mp4 at `path`, streaming frames; returns the frame count."""
    import imageio.v2 as imageio

    from .basis import Grid, RBFBasis
    from .field import Truth
    from .target import target_density

    s = result.scenario
    v = s.video
    r = Renderer(s)
    grid = Grid(*s.domain.size, s.domain.grid)
    texels = Grid(*s.domain.size, v.texture)  # the heat-map is evaluated at the texel centres
    rbf = RBFBasis(texels, s.model.n_basis, s.model.width)  # its axis tables, built once
    truth = Truth(s.field, s.duration)
    vmax = float(truth.on_grid(grid, 0.0).max())
    dt, every = s.rates.control_dt, s.ticks_per_sample
    times = np.arange(0.0, s.duration + 1e-9, v.speed / v.fps)
    trail_ticks = round(v.trail / dt)
    trail_step = max(1, trail_ticks // 60)  # at most ~60 segments per robot
    writer = imageio.get_writer(path, format="FFMPEG", fps=v.fps, codec="libx264",
                                pixelformat="yuv420p", macro_block_size=16,
                                ffmpeg_log_level="error", output_params=["-preset", "veryfast"])
    try:
        for f, t in enumerate(times):
            j = min(round(t / dt), len(result.t) - 1)
            k = j // every
            if v.floor == "truth":
                heat = truth.on_grid(texels, t) / vmax
            else:
                phi_hat = rbf.evaluate(result.a_hat[k]).mean(axis=0)
                if v.floor == "model":
                    heat = phi_hat / vmax
                else:
                    if result.method == "adaptive":
                        mu = target_density(phi_hat, texels, s.target.floor)
                    else:
                        mu = np.ones_like(phi_hat)
                    heat = mu / mu.max()
            k0 = max(0, k - round(v.trail * s.rates.sample_rate))
            r.floor(heat, result.samples[k0: k + 1].reshape(-1, 2))
            j0 = max(0, j - trail_ticks)
            idx = np.unique(np.r_[np.arange(j0, j + 1, trail_step), j])
            trails = result.positions[idx].transpose(1, 0, 2)
            text = (f"{result.method}   t = {t:5.1f} s   NRMSE = "
                    f"{result.metrics['nrmse'][k]:.3f}")
            writer.append_data(r.frame(result.positions[j], trails, text))
            if progress is not None:
                progress((f + 1) / len(times))
    finally:
        writer.close()
        r.close()
    return len(times)
