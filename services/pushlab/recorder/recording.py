"""One episode's Rerun recording: messages are buffered as columns and sent with ``send_columns``.

Per-tick streams (joints, zmp) and body poses go into column buffers; ``flush()`` turns each buffer
into a few numpy arrays and one ``send_columns`` call per entity, so a tick costs a few list
appends here instead of dozens of ``log`` calls. Rare events (push, strategy, prediction, status,
summary) are logged directly.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import rerun as rr

from pushlab.recorder import layout as L
from pushlab.recorder.blueprint import blueprint
from pushlab.recorder.model import RobotModel
from pushlab.robot import BALL_BODY, JOINT_NAMES, ROOT_BODY

NAN2 = (math.nan, math.nan)
ARROW_M_PER_NS = 0.04  # push arrow length per N s of impulse
FLOOR_Z = 0.002  # ground quantities are drawn just above the floor
PARKED_BELOW_Z = -1.0  # the sim parks the ball under the floor between pushes
POLYGON_TOL_M = 1e-3  # the support polygon is logged again once a vertex moved this far
COLORS = {
    "zmp": (230, 60, 60), "zmp_ref": (60, 120, 230), "cp": (240, 170, 20), "com": (40, 170, 80),
    "support": (90, 90, 90), "push": (255, 40, 200),
}
REGION_COLORS = {
    "single_support_safe": (40, 170, 80), "double_support_safe": (60, 120, 230), "cog_path": (240, 170, 20),
    "outside": (230, 40, 40),
}
STRATEGY_LEVEL = {"walk": "INFO", "hold": "WARN", "ankle": "INFO", "hip": "WARN", "step": "WARN"}


@dataclass
class _Ticks:
    """A column buffer: the index (seq, t) and named per-row values."""

    seq: list[int] = field(default_factory=list)
    t: list[float] = field(default_factory=list)
    cols: dict[str, list] = field(default_factory=dict)

    def add(self, seq: int, t: float, **values) -> None:
        self.seq.append(seq)
        self.t.append(t)
        for k, v in values.items():
            self.cols.setdefault(k, []).append(v)

    def __len__(self) -> int:
        return len(self.seq)

    def take(self) -> tuple[list[rr.TimeColumn], dict[str, list]]:
        idx = [rr.TimeColumn(L.STEP, sequence=np.asarray(self.seq, dtype=np.int64)),
               rr.TimeColumn(L.SIM_TIME, duration=np.asarray(self.t, dtype=np.float64))]
        cols = self.cols
        self.seq, self.t, self.cols = [], [], {}
        return idx, cols


def _xy(v) -> tuple[float, float]:
    return NAN2 if v is None else (float(v[0]), float(v[1]))


def _closed(poly: Sequence[Sequence[float]]) -> list:
    return [*poly, poly[0]] if len(poly) > 2 else list(poly)


def polygon_changed(last: Sequence[Sequence[float]] | None, poly: Sequence[Sequence[float]]) -> bool:
    """Whether ``poly`` differs from ``last`` (vertex count, or a vertex moved ``POLYGON_TOL_M``).

    The support polygon only changes when a foot lands or lifts, so it is logged on change, not
    every tick (it is the costliest per-row entity).
    """
    if last is None or len(last) != len(poly):
        return True
    return any(abs(a[0] - b[0]) > POLYGON_TOL_M or abs(a[1] - b[1]) > POLYGON_TOL_M
               for a, b in zip(last, poly, strict=True))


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
        self._joints = _Ticks()
        self._zmp = _Ticks()
        self._poly = _Ticks()
        self._last_poly: list | None = None
        self._pending = 0
        self._bodies: dict[str, _Ticks] = {}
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
        self.summary: dict | None = None
        self.closed = False
        if model is not None:
            self._log_shapes(model)
        self._log_styles()

    # -- static ------------------------------------------------------------------------------
    def _log_shapes(self, model: RobotModel) -> None:
        for body, shapes in model.bodies.items():
            path = L.body_geoms(self.robot, body)
            for kind in ("box", "capsule", "sphere"):
                ss = [s for s in shapes if s.kind == kind]
                if not ss:
                    continue
                colors = [tuple(int(255 * c) for c in s.rgba) for s in ss]
                quats = [rr.Quaternion(xyzw=s.quat) for s in ss]
                if kind == "box":
                    arch = rr.Boxes3D(half_sizes=[s.size for s in ss], centers=[s.pos for s in ss],
                                      quaternions=quats, colors=colors, fill_mode="solid")
                elif kind == "capsule":
                    arch = rr.Capsules3D(radii=[s.size[0] for s in ss], lengths=[s.size[1] for s in ss],
                                         translations=[s.pos for s in ss], quaternions=quats, colors=colors)
                else:
                    arch = rr.Ellipsoids3D(half_sizes=[(s.size[0],) * 3 for s in ss], centers=[s.pos for s in ss],
                                           colors=colors, fill_mode="solid")
                self.rec.log(f"{path}/{kind}", arch, static=True)

    def _log_styles(self) -> None:
        """Static colours and sizes of the per-tick entities (their rows carry only positions)."""
        r = self.robot
        styles = [(L.zmp(r, L.REFERENCE), COLORS["zmp_ref"], 0.012), (L.capture_point(r), COLORS["cp"], 0.014),
                  (L.zmp(r, L.MEASURED), None, 0.016)]
        for path, color, radius in styles:
            kw = {} if color is None else {"colors": [color]}
            self.rec.log(path, rr.Points3D.from_fields(radii=[radius], **kw), static=True)
        self.rec.log(L.com(r), rr.Points3D.from_fields(radii=[0.02], colors=[COLORS["com"]]), static=True)
        self.rec.log(L.support_polygon(r), rr.LineStrips3D.from_fields(colors=[COLORS["support"]], radii=[0.003]),
                     static=True)
        for axis in ("x", "y"):
            for which, color in ((L.MEASURED, COLORS["zmp"]), (L.REFERENCE, COLORS["zmp_ref"])):
                self.rec.log(L.zmp_plot(axis, which), rr.SeriesLines(colors=[color], names=[f"ZMP {axis} {which}"]),
                             static=True)
            self.rec.log(L.capture_point_plot(axis), rr.SeriesLines(colors=[COLORS["cp"]], names=[f"CP {axis}"]),
                         static=True)
        for name in self.joint_names:
            self.rec.log(L.joint(name), rr.SeriesLines(names=[f"{name} {s}" for s in L.JOINT_SERIES],
                                                       widths=[1.5, 0.8]), static=True)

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

    def add_joints(self, m: dict) -> None:
        self._tick("joints", m["seq"], m["t"])
        q_des = m.get("q_des")
        self._joints.add(m["seq"], m["t"], q=m["q"], q_des=q_des if q_des is not None else [math.nan] * len(m["q"]))
        self.rows["joints"] += 1
        self._pending += 1

    def add_zmp(self, m: dict) -> None:
        seq, t = m["seq"], m["t"]
        self._tick("zmp", seq, t)
        com = m.get("com") or (math.nan,) * 3
        self._zmp.add(seq, t, zmp=_xy(m.get("zmp")), ref=_xy(m.get("zmp_ref")), cp=_xy(m.get("capture_point")),
                      com=com, region=m.get("region", ""))
        poly = m.get("support_polygon") or []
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

    def add_bodies(self, m: dict) -> None:
        bodies = m["bodies"]
        trunk = bodies.get(ROOT_BODY)
        if trunk is not None:
            self._trunk = tuple(trunk["pos"])
        for name, pose in bodies.items():
            if self._drawn is not None and name not in self._drawn:
                continue  # a link without shapes (hip yaw / roll, ankle): nothing to pose
            buf = self._bodies.get(name)
            if buf is None:
                buf = self._bodies[name] = _Ticks()
            w, x, y, z = pose["quat"]
            pos, scale = pose["pos"], 1.0
            if name == BALL_BODY and pos[2] < PARKED_BELOW_Z and self._trunk is not None:
                pos, scale = self._trunk, 0.0  # parked under the floor: hidden, out of the view's bounds
            buf.add(m["seq"], m["t"], pos=pos, quat=(x, y, z, w), scale=scale)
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

    def add_push(self, m: dict) -> None:
        t = float(m.get("time_s", 0.0))
        vec = np.asarray(m.get("impulse_vec") or [m.get("impulse_ns", 0.0), 0.0, 0.0], dtype=float)
        arrow = vec * ARROW_M_PER_NS
        tip = np.asarray(self._trunk if self._trunk is not None else (0.0, 0.0, 0.8), dtype=float)
        tip = tip + np.array([0.0, 0.0, 0.25])
        self._set_time(t)
        label = f"{m.get('level', '?')} {m.get('impulse_ns', 0.0):.2f} N s"
        self.rec.log(L.push_arrow(self.robot), rr.Arrows3D(vectors=[arrow], origins=[tip - arrow],
                                                           colors=[COLORS["push"]], labels=[label], radii=[0.012]))
        text = (f"push {m.get('level', '?')}: impulse {m.get('impulse_ns', 0.0):.2f} N s, "
                f"ball {m.get('ball_speed_mps', 0.0):.2f} m/s, COM dv {m.get('delta_v_mps', 0.0):+.3f} m/s")
        for k in ("strategy", "recovered"):
            if k in m:
                text += f", {k} {m[k]}"
        self.rec.log(L.PUSH_LOG, rr.TextLog(text, level="WARN"))
        self.rows["push"] += 1

    def add_strategy(self, m: dict) -> None:
        self._set_time(m["t"], m.get("seq"))
        s = m.get("strategy")
        self.rec.log(L.STRATEGY_LOG, rr.TextLog(f"strategy {m.get('previous')} -> {s}",
                                                 level=STRATEGY_LEVEL.get(s, "INFO")))
        self.rows["strategy"] += 1

    def add_prediction(self, m: dict) -> None:
        t = m.get("t")
        if t is None:  # at the end of the episode (or of what was seen of it)
            t = self.summary.get("sim_time_s", 0.0) if self.summary else self._last_t
        self._set_time(float(t))
        parts = [f"{m.get('task', '?')}: {m.get('label', '?')}"]
        if m.get("truth") is not None:
            parts.append(f"(true {m['truth']})")
        if m.get("model_id"):
            parts.append(f"model {m['model_id']}")
        self.rec.log(L.CLASSIFIER_LOG, rr.TextLog("classifier " + " ".join(parts), level="INFO"))
        self.rows["prediction"] += 1

    def add_status(self, m: dict) -> None:
        """The sim's state and health, logged when they change (controllers' status is skipped)."""
        if m.get("role", "sim") != "sim":
            return
        key = (m.get("state"), m.get("health"), m.get("degrade_reason"))
        if key == self._last_status:
            return
        self._last_status = key
        self._set_time(float(m.get("t") or 0.0), m.get("seq"))
        level = "WARN" if m.get("degraded") else "INFO"
        reason = f" ({m['degrade_reason']})" if m.get("degrade_reason") else ""
        self.rec.log(L.STATUS_LOG, rr.TextLog(f"sim {m.get('state')} / {m.get('health')}{reason}", level=level))
        self.rows["status"] += 1

    def add_summary(self, m: dict) -> None:
        self.flush()
        self.summary = m
        t = float(m.get("sim_time_s", 0.0))
        if len(self._com_seg) > 1:
            self._log_com_segment(t)
        self._set_time(t)
        for p in m.get("pushes") or []:
            if "recovered" in p:
                outcome = "recovered" if p["recovered"] else "not recovered (fell)"
                self.rec.log(L.PUSH_LOG, rr.TextLog(f"push {p.get('level', '?')}: {outcome}, strategy "
                                                    f"{p.get('strategy', '?')}", level="INFO" if p["recovered"]
                                                    else "ERROR"))
        self.rec.log(L.SUMMARY, rr.TextDocument(_summary_markdown(self.robot, self.episode, m),
                                                media_type="text/markdown"))

    # -- flushing ----------------------------------------------------------------------------
    def pending(self) -> int:
        """Messages buffered since the last flush."""
        return self._pending

    def flush(self) -> None:
        """Send every buffered column (one ``send_columns`` per entity)."""
        if len(self._joints):
            self._flush_joints()
        if len(self._zmp):
            self._flush_zmp()
        if len(self._poly):
            self._flush_polygon()
        self._pending = 0
        for name, buf in self._bodies.items():
            if len(buf):
                idx, c = buf.take()
                path = L.body(self.robot, name)
                extra = {}
                if name == BALL_BODY:  # every chunk carries it: a later one must undo a zero scale
                    extra["scale"] = np.repeat(np.asarray(c["scale"], dtype=np.float32)[:, None], 3, axis=1)
                self.rec.send_columns(path, indexes=idx, columns=rr.Transform3D.columns(
                    translation=np.asarray(c["pos"], dtype=np.float32),
                    quaternion=np.asarray(c["quat"], dtype=np.float32), **extra))

    def _flush_joints(self) -> None:
        idx, c = self._joints.take()
        both = np.stack([np.asarray(c["q"], dtype=np.float64), np.asarray(c["q_des"], dtype=np.float64)], axis=2)
        twos = np.full(len(both), 2, dtype=np.int32)
        send = self.rec.send_columns
        for j, name in enumerate(self.joint_names[: both.shape[1]]):
            send(L.joint(name), indexes=idx, columns=rr.Scalars.columns(scalars=both[:, j, :].ravel()).partition(twos))

    def _flush_zmp(self) -> None:
        idx, c = self._zmp.take()
        send = self.rec.send_columns
        zmp, ref, cp = (np.asarray(c[k], dtype=np.float64) for k in ("zmp", "ref", "cp"))
        com = np.asarray(c["com"], dtype=np.float64)
        has = np.isfinite(zmp).all(axis=1)
        for axis, i in (("x", 0), ("y", 1)):
            send(L.zmp_plot(axis, L.MEASURED), indexes=idx, columns=rr.Scalars.columns(scalars=zmp[:, i]))
            send(L.zmp_plot(axis, L.REFERENCE), indexes=idx, columns=rr.Scalars.columns(scalars=ref[:, i]))
            send(L.capture_point_plot(axis), indexes=idx, columns=rr.Scalars.columns(scalars=cp[:, i]))
        region_rgb = np.asarray([REGION_COLORS.get(r, (128, 128, 128)) for r in c["region"]], dtype=np.uint8)

        def ground(name: str, xy: np.ndarray, mask: np.ndarray, rgb: np.ndarray | None = None) -> None:
            sel = xy[mask]
            kw = {} if rgb is None else {"colors": rgb[mask]}
            p3 = np.hstack([sel, np.full((len(sel), 1), FLOOR_Z)])
            send(name, indexes=idx, columns=rr.Points3D.columns(positions=p3, **kw).partition(mask.astype(np.int32)))

        ground(L.zmp(self.robot, L.MEASURED), zmp, has, region_rgb)
        ground(L.zmp(self.robot, L.REFERENCE), ref, np.isfinite(ref).all(axis=1))
        ground(L.capture_point(self.robot), cp, np.isfinite(cp).all(axis=1))
        com_ok = np.isfinite(com).all(axis=1)
        send(L.com(self.robot), indexes=idx,
             columns=rr.Points3D.columns(positions=com[com_ok]).partition(com_ok.astype(np.int32)))

    def _flush_polygon(self) -> None:
        idx, c = self._poly.take()
        send = self.rec.send_columns
        polys = [_closed(p) for p in c["poly"]]
        plens = np.asarray([1 if p else 0 for p in polys], dtype=np.int32)
        strips3 = [np.hstack([xy, np.full((len(xy), 1), FLOOR_Z, dtype=np.float32)])
                   for xy in (np.asarray(p, dtype=np.float32) for p in polys if p)]
        send(L.support_polygon(self.robot), indexes=idx,
             columns=rr.LineStrips3D.columns(strips=strips3).partition(plens))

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


def _summary_markdown(robot: str, episode: str, s: dict) -> str:
    lines = [f"# {robot} — episode {episode}", "",
             f"- gait **{s.get('gait')}**, speed {s.get('speed_mps')} m/s, {s.get('steps_completed')}"
             f"/{s.get('steps_planned')} steps, sim time {s.get('sim_time_s', 0.0):.2f} s",
             f"- fell: **{s.get('fell')}**, end: {s.get('end_reason', '-')}",
             f"- ZMP in support {100 * (s.get('zmp_in_support_ratio') or 0.0):.1f} %, "
             f"tracking RMS {s.get('zmp_tracking_rms_m')}"]
    for p in s.get("pushes") or []:
        lines.append(f"- push {p.get('level')} at {p.get('time_s', 0.0):.2f} s: impulse "
                     f"{p.get('impulse_ns', 0.0):.2f} N s, COM dv {p.get('delta_v_mps', 0.0):+.3f} m/s"
                     + "".join(f", {k} {p[k]}" for k in ("strategy", "recovered") if k in p))
    lines.append(f"- trajectory sha256 `{s.get('trajectory_sha256', '')[:16]}…`")
    return "\n".join(lines)

