"""Column buffers of the per-tick entities and their ``send_columns`` calls (one per entity).

A tick costs a few list appends (``TickColumns.add``); a flush turns each buffer into numpy
arrays and one ``send_columns`` per entity.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import rerun as rr

from pushlab.recorder import layout as L
from pushlab.recorder.styles import COLORS, FLOOR_Z, OTHER_REGION_COLOR, REGION_COLORS
from pushlab.robot import BALL_BODY

POLYGON_TOL_M = 1e-3  # the support polygon is logged again once a vertex moved this far


@dataclass
class TickColumns:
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


def closed(poly: Sequence[Sequence[float]]) -> list:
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


def send_joints(rec: rr.RecordingStream, buf: TickColumns, joint_names: Sequence[str]) -> None:
    idx, c = buf.take()
    both = np.stack([np.asarray(c["q"], dtype=np.float64), np.asarray(c["q_des"], dtype=np.float64)], axis=2)
    twos = np.full(len(both), 2, dtype=np.int32)
    for j, name in enumerate(joint_names[: both.shape[1]]):
        rec.send_columns(L.joint(name), indexes=idx,
                         columns=rr.Scalars.columns(scalars=both[:, j, :].ravel()).partition(twos))


def send_zmp(rec: rr.RecordingStream, buf: TickColumns, robot: str) -> None:
    idx, c = buf.take()
    send = rec.send_columns
    zmp, ref, cp = (np.asarray(c[k], dtype=np.float64) for k in ("zmp", "ref", "cp"))
    com = np.asarray(c["com"], dtype=np.float64)
    has = np.isfinite(zmp).all(axis=1)
    for axis, i in (("x", 0), ("y", 1)):
        send(L.zmp_plot(axis, L.MEASURED), indexes=idx, columns=rr.Scalars.columns(scalars=zmp[:, i]))
        send(L.zmp_plot(axis, L.REFERENCE), indexes=idx, columns=rr.Scalars.columns(scalars=ref[:, i]))
        send(L.capture_point_plot(axis), indexes=idx, columns=rr.Scalars.columns(scalars=cp[:, i]))
    region_rgb = np.asarray([REGION_COLORS.get(r, OTHER_REGION_COLOR) for r in c["region"]], dtype=np.uint8)

    def ground(name: str, xy: np.ndarray, mask: np.ndarray, rgb: np.ndarray | None = None) -> None:
        sel = xy[mask]
        kw = {} if rgb is None else {"colors": rgb[mask]}
        p3 = np.hstack([sel, np.full((len(sel), 1), FLOOR_Z)])
        send(name, indexes=idx, columns=rr.Points3D.columns(positions=p3, **kw).partition(mask.astype(np.int32)))

    ground(L.zmp(robot, L.MEASURED), zmp, has, region_rgb)
    ground(L.zmp(robot, L.REFERENCE), ref, np.isfinite(ref).all(axis=1))
    ground(L.capture_point(robot), cp, np.isfinite(cp).all(axis=1))
    com_ok = np.isfinite(com).all(axis=1)
    send(L.com(robot), indexes=idx,
         columns=rr.Points3D.columns(positions=com[com_ok]).partition(com_ok.astype(np.int32)))


def send_polygon(rec: rr.RecordingStream, buf: TickColumns, robot: str) -> None:
    idx, c = buf.take()
    polys = [closed(p) for p in c["poly"]]
    plens = np.asarray([1 if p else 0 for p in polys], dtype=np.int32)
    strips3 = [np.hstack([xy, np.full((len(xy), 1), FLOOR_Z, dtype=np.float32)])
               for xy in (np.asarray(p, dtype=np.float32) for p in polys if p)]
    rec.send_columns(L.support_polygon(robot), indexes=idx,
                     columns=rr.LineStrips3D.columns(strips=strips3).partition(plens))


def send_body(rec: rr.RecordingStream, buf: TickColumns, robot: str, name: str) -> None:
    idx, c = buf.take()
    extra = {}
    if name == BALL_BODY:  # every chunk carries it: a later one must undo a zero scale
        extra["scale"] = np.repeat(np.asarray(c["scale"], dtype=np.float32)[:, None], 3, axis=1)
    rec.send_columns(L.body(robot, name), indexes=idx, columns=rr.Transform3D.columns(
        translation=np.asarray(c["pos"], dtype=np.float32), quaternion=np.asarray(c["quat"], dtype=np.float32),
        **extra))


__all__ = ["COLORS", "TickColumns", "polygon_changed", "send_body", "send_joints", "send_polygon", "send_zmp"]
