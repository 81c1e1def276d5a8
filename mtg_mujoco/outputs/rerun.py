"""An interactive record of runs: a Rerun recording (rerun-sdk, the optional `rerun` extra).

Entities, per method M, on the timeline `t` (seconds of simulated time):

    M/robots         Points2D: the robots' positions at every control tick [m], their colours
    M/samples        Points2D: where the team measured, at every sample instant
    M/model          Image: the model's phi_hat over A on a coarse grid (row 0 the far edge)
    M/metrics/NAME   Scalars: each column of metrics.csv at the sample instants
    truth            Image: the true phi on the same grid (once if it is static)

`log_results` writes stored results (replay); `Live` is an Episode observer that streams one
method while it runs (`run --rerun`). A target is a file (.rrd) or a viewer's address
(rerun+http://HOST:PORT/proxy).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..colors import SAMPLE, robot_color
from ..problem import Problem
from ..sim import Recorder, Result

SAMPLE_RGB = (np.array(SAMPLE[:3]) * 255).astype(np.uint8)
TEXELS = 48  # cells per axis of the heat-maps: a 300 s run stays a few MB
HINT = "rerun-sdk installed for a Rerun recording: pip install 'mtg_mujoco[rerun]'"


def _rerun():
    try:
        import rerun as rr
    except ImportError:
        raise RuntimeError("a Rerun recording needs " + HINT) from None
    return rr


def stream(target: str | Path, recording_id: str | None = None):
    """A RecordingStream to `target`: a file (.rrd, written atomically by the caller's choice
    of path) or a viewer's gRPC address."""
    rr = _rerun()
    rec = rr.RecordingStream("mtg_mujoco", recording_id=recording_id)
    text = str(target)
    if "://" in text:
        rec.connect_grpc(text)
    else:
        rec.save(text)
    return rec


def image(values: np.ndarray, scale: float) -> np.ndarray:
    """A field on the grid [ix, iy] as an image (rows from the far edge y = Ly down), in [0, 1]
    of `scale`, float32."""
    return np.ascontiguousarray((values / scale).T[::-1], dtype=np.float32)


def log_results(target: str | Path, p: Problem, results: Sequence[Result]) -> None:
    """Every result (of one scenario) into one recording at `target`, in columns."""
    rr = _rerun()
    rec = stream(target)
    grid, rbf = p.texels(TEXELS)
    scale = p.phi_max
    N = p.scenario.team.n_robots
    colors = (np.array([robot_color(i) for i in range(N)]) * 255).astype(np.uint8)
    truth_t = results[0].t_s if p.truth.moving else results[0].t_s[:1]
    for t in truth_t:
        rec.set_time("t", duration=float(t))
        rec.log("truth", rr.Image(image(p.truth.on_grid(grid, float(t)), scale)))
    for r in results:
        m = r.method
        n = len(r.t)
        rec.send_columns(f"{m}/robots", indexes=[rr.TimeColumn("t", duration=r.t)],
                         columns=rr.Points2D.columns(
                             positions=r.positions.reshape(-1, 2),
                             colors=np.tile(colors, (n, 1)),
                             radii=np.full(n * N, p.scenario.dynamics.radius)
                         ).partition([N] * n))
        k = len(r.t_s)
        rec.send_columns(f"{m}/samples", indexes=[rr.TimeColumn("t", duration=r.t_s)],
                         columns=rr.Points2D.columns(
                             positions=r.samples.reshape(-1, 2),
                             colors=np.tile(SAMPLE_RGB, (k * N, 1))).partition([N] * k))
        for key, v in r.metrics.items():
            ok = np.isfinite(v)
            rec.send_columns(f"{m}/metrics/{key}",
                             indexes=[rr.TimeColumn("t", duration=r.t_s[ok])],
                             columns=rr.Scalars.columns(scalars=v[ok]))
        for t, a in zip(r.t_s, r.a_hat):
            rec.set_time("t", duration=float(t))
            rec.log(f"{m}/model", rr.Image(image(rbf.evaluate(a).mean(axis=0), scale)))
    rec.flush()
    rec.disconnect()


class Live:
    """Observes an Episode and streams it as it runs: positions at every tick, samples, the
    model and the metrics a Recorder before it among the observers computed, at every sample
    instant."""

    def __init__(self, target: str | Path, p: Problem, method: str, recording_id: str):
        self.rr = _rerun()
        self.rec = stream(target, recording_id)
        self.p, self.m = p, method
        self.grid, self.rbf = p.texels(TEXELS)
        N = p.scenario.team.n_robots
        self.colors = (np.array([robot_color(i) for i in range(N)]) * 255).astype(np.uint8)

    def on_tick(self, ep, u) -> None:
        self.rec.set_time("t", duration=ep.t)
        self.rec.log(f"{self.m}/robots", self.rr.Points2D(
            ep.x, colors=self.colors, radii=self.p.scenario.dynamics.radius))

    def on_sample(self, ep) -> None:
        rr, rec, m = self.rr, self.rec, self.m
        rec.set_time("t", duration=ep.t)
        rec.log(f"{m}/samples", rr.Points2D(ep.x, colors=SAMPLE_RGB))
        rec.log(f"{m}/model", rr.Image(image(self.rbf.evaluate(ep.model.a_hat).mean(axis=0),
                                             self.p.phi_max)))
        for o in ep.observers:  # the metrics, as the run's Recorder computed them
            if isinstance(o, Recorder):
                for key, v in o.metrics.items():
                    if np.isfinite(v[ep.k]):
                        rec.log(f"{m}/metrics/{key}", rr.Scalars(float(v[ep.k])))

    def close(self) -> None:
        self.rec.flush()
        self.rec.disconnect()
