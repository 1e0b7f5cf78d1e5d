"""What the plant measures of a sensed state: support polygons, the Fig. 1 region, ZMP and
capture-point margins (``ZmpMeasurement``, the ``pushlab/<robot>/zmp`` message).

No controller reads these, so the world hands out a ``DeferredMeasurement``: the inputs taken
now, the polygons and margins computed when a field is first read (for the ``zmp`` message, when it
is sent), or only the margins (``DeferredMeasurement.margins``, for the episode's log when the
log is read)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass

from pushlab.config import GRAVITY, SAFE_MARGIN_M
from pushlab.support import Sole, classify_region, signed_distance, support_polygon
from pushlab.vocabulary import Region


@dataclass
class ZmpMeasurement:
    zmp: list[float] | None
    zmp_ref: list[float]
    support_polygon: list[list[float]]  # soles in contact (unshrunk)
    safe_polygon: list[list[float]]  # soles shrunk by SAFE_MARGIN_M
    region: str  # Region
    margin: float | None  # distance of the ZMP inside the soles' polygon (negative outside)
    safe_margin: float | None  # distance inside the safe polygon
    capture_point: list[float]
    cp_margin: float | None  # distance of the capture point inside the soles' polygon (negative outside)
    com: list[float]
    contact: list[bool]

    def to_dict(self) -> dict:
        return asdict(self)


def measure(
    soles: Sequence[Sole],
    zmp: tuple[float, float] | None,
    zmp_ref: Sequence[float],
    com: Sequence[float],
    com_vel: Sequence[float],
    contact: list[bool],
    sole_half_length: float,
    sole_half_width: float,
) -> ZmpMeasurement:
    """Support polygon, region and margins of the soles in contact, the measured ZMP and the COM
    (position and velocity: the capture point of the linear inverted pendulum at the COM height)."""
    poly, safe, (cp, margin, safe_margin, region, cp_margin) = _polygons_and_margins(
        soles, zmp, com, com_vel, sole_half_length, sole_half_width)
    return ZmpMeasurement(
        zmp=None if zmp is None else list(zmp),
        zmp_ref=list(zmp_ref),
        support_polygon=[] if poly is None else [list(p) for p in poly],
        safe_polygon=[] if safe is None else [list(p) for p in safe],
        region=region,
        margin=margin,
        safe_margin=safe_margin,
        capture_point=cp,
        cp_margin=cp_margin,
        com=[float(c) for c in com],
        contact=contact,
    )


#: What the episode's log keeps of a measurement: capture point, margin, safe margin, region, CP margin.
Margins = tuple[list[float], float | None, float | None, str, float | None]


def margins(
    soles: Sequence[Sole],
    zmp: tuple[float, float] | None,
    zmp_ref: Sequence[float],
    com: Sequence[float],
    com_vel: Sequence[float],
    contact: list[bool],
    sole_half_length: float,
    sole_half_width: float,
) -> Margins:
    """The log's part of ``measure(...)`` (the same numbers), without building the message."""
    return _polygons_and_margins(soles, zmp, com, com_vel, sole_half_length, sole_half_width)[2]


def _polygons_and_margins(soles, zmp, com, com_vel, sole_half_length, sole_half_width):
    poly = support_polygon(soles, sole_half_length, sole_half_width)
    safe = support_polygon(soles, sole_half_length, sole_half_width, SAFE_MARGIN_M)
    omega = math.sqrt(GRAVITY / max(float(com[2]), 1e-3))
    has = zmp is not None and poly is not None
    safe_margin = signed_distance(safe, zmp) if has else None
    cp = (float(com[0] + com_vel[0] / omega), float(com[1] + com_vel[1] / omega))
    return poly, safe, (
        list(cp),
        signed_distance(poly, zmp) if has else None,
        safe_margin,
        classify_region(zmp, soles, safe, safe_margin=safe_margin) if has else Region.OUTSIDE,
        signed_distance(poly, cp) if poly is not None else None,
    )


class DeferredMeasurement:
    """``measure(*args)`` computed on first use; reads like the ``ZmpMeasurement`` it gives."""

    __slots__ = ("_args", "_value")

    def __init__(self, *args):
        self._args = args
        self._value: ZmpMeasurement | None = None

    def resolve(self) -> ZmpMeasurement:
        if self._value is None:
            self._value = measure(*self._args)
            self._args = ()
        return self._value

    def margins(self) -> Margins:
        """``margins(*args)``: the log's values, without resolving the whole measurement."""
        v = self._value
        if v is not None:
            return (v.capture_point, v.margin, v.safe_margin, v.region, v.cp_margin)
        return margins(*self._args)

    def packed_inputs(self) -> tuple | None:
        """The arguments of ``margins`` while it is not resolved (None once it is), packed for a
        log that keeps one per tick: numbers and tuples of numbers in one tuple (the soles as
        ``n, x, y, z, yaw, ...``, the lists as tuples). The collector stops tracking a tuple only
        once it finds its items untracked, one level of nesting per collection: the world's lists
        and nested soles would stay tracked. ``margins_of_packed`` takes it."""
        if self._value is not None:
            return None
        soles, *rest = self._args
        return (len(soles), *[v for pos, yaw in soles for v in (*pos, yaw)],
                *[tuple(a) if isinstance(a, list) else a for a in rest])

    @staticmethod
    def margins_of_packed(packed: tuple) -> Margins:
        """``margins`` of the arguments ``packed_inputs`` gave."""
        n = packed[0]
        soles = [(packed[1 + 4 * k:4 + 4 * k], packed[4 + 4 * k]) for k in range(n)]
        return margins(soles, *packed[1 + 4 * n:])

    def __getattr__(self, name: str):
        if name.startswith("_"):  # copy, pickle and unset slots: no forwarding (it would recurse)
            raise AttributeError(name)
        return getattr(self.resolve(), name)

    def to_dict(self) -> dict:
        return self.resolve().to_dict()


__all__ = ["DeferredMeasurement", "Margins", "ZmpMeasurement", "margins", "measure"]
