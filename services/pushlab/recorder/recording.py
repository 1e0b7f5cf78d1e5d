"""One episode's Rerun recording, fed typed messages (``pushlab.transport.messages``).

Per-tick streams (joints, zmp) and body poses go into column buffers (``columns.py``);
``flush()`` sends each buffer with one ``send_columns`` per entity, so a tick costs a few list
appends here instead of dozens of ``log`` calls. Rare events (push, strategy, prediction,
status, summary) are logged directly, with the texts of ``events.py``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import rerun as rr

from pushlab.recorder import columns
from pushlab.recorder import events as ev
from pushlab.recorder import layout as L
from pushlab.recorder.blueprint import blueprint
from pushlab.recorder.columns import TickColumns, polygon_changed
from pushlab.recorder.model import RobotModel
from pushlab.recorder.styles import COLORS, STRATEGY_LEVEL, log_shapes, log_styles
from pushlab.robot import BALL_BODY, JOINT_NAMES, ROOT_BODY
from pushlab.transport.messages import (
    BodiesMsg,
    EpisodeMsg,
    JointsMsg,
    PredictionMsg,
    PushMsg,
    StatusMsg,
    StrategyMsg,
    ZmpMsg,
)

NAN2 = (math.nan, math.nan)
ARROW_M_PER_NS = 0.04  # push arrow length per N s of impulse
ARROW_ABOVE_TRUNK_M = 0.25
PARKED_BELOW_Z = -1.0  # the sim parks the ball under the floor between pushes
#: The parked ball's scale: too small to see, but not zero (the viewer rejects a singular transform
#: with "invalid transform for component `Transform3D:scale`").
PARKED_SCALE = 1e-6
SIM_ROLE = "sim"
__all__ = ["EpisodeRecording", "polygon_changed"]


def _xy(v: Sequence[float] | None) -> tuple[float, float]:
    return NAN2 if v is None else (float(v[0]), float(v[1]))


class EpisodeRecording:
    """The ``.rrd`` of one episode of one robot (file sink, optionally also a gRPC server)."""

    def __init__(self, robot: str, episode: str, path: Path, model: RobotModel | None = None,
                 grpc_url: str | None = None):
        self.robot, self.episode, self.path = robot, episode, Path(path)
        self.rec = rr.RecordingStream(L.APP_ID, recording_id=f"{robot}-{episode}")
        sinks: list = [rr.FileSink(str(self.path))]
        if grpc_url:
            sinks.append(rr.GrpcSink(grpc_url))
        self.rec.set_sinks(*sinks)
        self.rec.send_recording_name(f"{robot} {episode}")
        self.rec.send_blueprint(blueprint(robot))
        self.model = model
        self._drawn: set[str] | None = set(model.bodies) if model is not None else None
        self.joint_names: tuple[str, ...] = tuple(model.joint_names) if model and model.joint_names else JOINT_NAMES
        self._joints = TickColumns()
        self._zmp = TickColumns()
        self._poly = TickColumns()
        self._last_poly: list | None = None
        self._pending = 0
        self._bodies: dict[str, TickColumns] = {}
        self._trunk: tuple[float, float, float] | None = None
        self._com_seg: list[tuple[float, float, float]] = []
        self._com_seg_k = 0
        self._clock: tuple[int, float, float] | None = None  # seq0, t0, dt
        self._last_t = 0.0
        self._last_status: tuple | None = None
        self.rows: dict[str, int] = {"joints": 0, "zmp": 0, "support_polygon": 0, "bodies": 0, "push": 0,
                                     "strategy": 0, "prediction": 0, "status": 0}
        self.last_seq = {"joints": -1, "zmp": -1}
        self.gaps = 0  # ticks missing between consecutive joints / zmp messages
        self.summary: EpisodeMsg | None = None
        self.closed = False
        if model is not None:
            log_shapes(self.rec, robot, model)
        log_styles(self.rec, robot, self.joint_names)

    # -- per tick ----------------------------------------------------------------------------
    def _tick(self, stream: str, seq: int, t: float) -> None:
        self._last_t = max(self._last_t, float(t))
        last = self.last_seq[stream]
        if last >= 0 and seq > last + 1:
            self.gaps += seq - last - 1
        self.last_seq[stream] = max(last, seq)
        if self._clock is None:
            self._clock = (seq, t, 0.0)
        elif self._clock[2] == 0.0 and seq > self._clock[0]:
            s0, t0, _ = self._clock
            self._clock = (s0, t0, (t - t0) / (seq - s0))

    def add_joints(self, m: JointsMsg) -> None:
        self._tick("joints", m.seq, m.t)
        self._joints.add(m.seq, m.t, q=m.q, q_des=m.q_des if m.q_des is not None else [math.nan] * len(m.q))
        self.rows["joints"] += 1
        self._pending += 1

    def add_zmp(self, m: ZmpMsg) -> None:
        seq, t = m.seq, m.t
        self._tick("zmp", seq, t)
        com = m.com
        self._zmp.add(seq, t, zmp=_xy(m.zmp), ref=_xy(m.zmp_ref), cp=_xy(m.capture_point), com=com, region=m.region)
        poly = m.support_polygon
        if polygon_changed(self._last_poly, poly):
            self._poly.add(seq, t, poly=poly)
            self._last_poly = poly
            self.rows["support_polygon"] += 1
        self.rows["zmp"] += 1
        self._pending += 1
        self._com_trail(t, com)

    def _com_trail(self, t: float, com: Sequence[float]) -> None:
        """A trail of the COM, one strip entity per ``COM_PATH_SEGMENT_S`` of sim time."""
        if any(not math.isfinite(c) for c in com):
            return
        self._com_seg.append((float(com[0]), float(com[1]), float(com[2])))
        k = int(t // L.COM_PATH_SEGMENT_S)
        if k > self._com_seg_k and len(self._com_seg) > 1:
            self._log_com_segment(t)
            self._com_seg_k = k

    def _log_com_segment(self, t: float) -> None:
        pts = self._com_seg[::4] + [self._com_seg[-1]]
        self._set_time(t)
        path = L.com_path(self.robot, self._com_seg_k)
        self.rec.log(path, rr.LineStrips3D([pts], colors=[COLORS["com"]], radii=[0.004]))
        self._com_seg = [self._com_seg[-1]]

    def add_bodies(self, m: BodiesMsg) -> None:
        bodies = m.bodies
        trunk = bodies.get(ROOT_BODY)
        if trunk is not None:
            self._trunk = tuple(trunk.pos)
        for name, pose in bodies.items():
            if self._drawn is not None and name not in self._drawn:
                continue  # a link without shapes (hip yaw / roll, ankle): nothing to pose
            buf = self._bodies.get(name)
            if buf is None:
                buf = self._bodies[name] = TickColumns()
            w, x, y, z = pose.quat
            pos, scale = pose.pos, 1.0
            if name == BALL_BODY and pos[2] < PARKED_BELOW_Z and self._trunk is not None:
                pos, scale = self._trunk, PARKED_SCALE  # parked under the floor: hidden, out of the view's bounds
            buf.add(m.seq, m.t, pos=pos, quat=(x, y, z, w), scale=scale)
        self.rows["bodies"] += 1
        self._pending += 1

    # -- events ------------------------------------------------------------------------------
    def _set_time(self, t: float, seq: int | None = None) -> None:
        if seq is None:
            seq = self.seq_at(t)
        self.rec.set_time(L.STEP, sequence=int(seq))
        self.rec.set_time(L.SIM_TIME, duration=float(t))

    def seq_at(self, t: float) -> int:
        """The control tick at sim time ``t`` (from the ticks seen so far)."""
        if self._clock is None or self._clock[2] <= 0.0:
            return 0 if self._clock is None else self._clock[0]
        s0, t0, dt = self._clock
        return max(0, int(round(s0 + (t - t0) / dt)))

    def add_push(self, m: PushMsg) -> None:
        arrow = np.asarray(m.impulse_vec, dtype=float) * ARROW_M_PER_NS
        tip = np.asarray(self._trunk if self._trunk is not None else (0.0, 0.0, 0.8), dtype=float)
        tip = tip + np.array([0.0, 0.0, ARROW_ABOVE_TRUNK_M])
        self._set_time(m.time_s)
        self.rec.log(L.push_arrow(self.robot), rr.Arrows3D(vectors=[arrow], origins=[tip - arrow],
                                                           colors=[COLORS["push"]], labels=[ev.push_label(m)],
                                                           radii=[0.012]))
        self.rec.log(L.PUSH_LOG, rr.TextLog(ev.push_text(m), level="WARN"))
        self.rows["push"] += 1

    def add_strategy(self, m: StrategyMsg) -> None:
        self._set_time(m.t, m.seq)
        self.rec.log(L.STRATEGY_LOG, rr.TextLog(ev.strategy_text(m), level=STRATEGY_LEVEL.get(m.strategy, "INFO")))
        self.rows["strategy"] += 1

    def add_prediction(self, m: PredictionMsg) -> None:
        t = m.t
        if t is None:  # at the end of the episode (or of what was seen of it)
            t = self.summary.sim_time_s if self.summary else self._last_t
        self._set_time(float(t))
        self.rec.log(L.CLASSIFIER_LOG, rr.TextLog(ev.prediction_text(m), level="INFO"))
        self.rows["prediction"] += 1

    def add_status(self, m: StatusMsg) -> None:
        """The sim's state and health, logged when they change (controllers' status is skipped)."""
        if m.role != SIM_ROLE:
            return
        key = (m.state, m.health, m.degrade_reason)
        if key == self._last_status:
            return
        self._last_status = key
        self._set_time(float(m.t or 0.0), m.seq)
        self.rec.log(L.STATUS_LOG, rr.TextLog(ev.status_text(m), level="WARN" if m.degraded else "INFO"))
        self.rows["status"] += 1

    def add_summary(self, m: EpisodeMsg) -> None:
        self.flush()
        self.summary = m
        t = m.sim_time_s
        if len(self._com_seg) > 1:
            self._log_com_segment(t)
        self._set_time(t)
        for text, recovered in ev.outcome_texts(m):
            self.rec.log(L.PUSH_LOG, rr.TextLog(text, level="INFO" if recovered else "ERROR"))
        self.rec.log(L.SUMMARY, rr.TextDocument(ev.summary_markdown(self.robot, self.episode, m),
                                                media_type="text/markdown"))

    # -- flushing ----------------------------------------------------------------------------
    def pending(self) -> int:
        """Messages buffered since the last flush."""
        return self._pending

    def flush(self) -> None:
        """Send every buffered column (one ``send_columns`` per entity)."""
        if len(self._joints):
            columns.send_joints(self.rec, self._joints, self.joint_names)
        if len(self._zmp):
            columns.send_zmp(self.rec, self._zmp, self.robot)
        if len(self._poly):
            columns.send_polygon(self.rec, self._poly, self.robot)
        self._pending = 0
        for name, buf in self._bodies.items():
            if len(buf):
                columns.send_body(self.rec, buf, self.robot, name)

    def close(self) -> Path:
        """Flush and close the file (idempotent); returns its path."""
        if not self.closed:
            self.flush()
            if len(self._com_seg) > 1:
                self._log_com_segment(self._com_seg_t())
            self.rec.flush()
            self.rec.disconnect()
            self.closed = True
        return self.path

    def _com_seg_t(self) -> float:
        return (self._com_seg_k + 1) * L.COM_PATH_SEGMENT_S

    def stats(self) -> dict:
        return {"robot": self.robot, "episode": self.episode, "path": str(self.path), "rows": dict(self.rows),
                "gaps": self.gaps}
