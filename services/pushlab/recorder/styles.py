"""How a recording looks: colours, sizes, and the static entities (robot shapes, series styles)."""

from __future__ import annotations

from collections.abc import Sequence

import rerun as rr

from pushlab.recorder import layout as L
from pushlab.recorder.model import RobotModel
from pushlab.vocabulary import Region, Strategy

FLOOR_Z = 0.002  # ground quantities are drawn just above the floor
COLORS = {
    "zmp": (230, 60, 60), "zmp_ref": (60, 120, 230), "cp": (240, 170, 20), "com": (40, 170, 80),
    "support": (90, 90, 90), "push": (255, 40, 200),
}
REGION_COLORS = {
    Region.SINGLE_SUPPORT_SAFE: (40, 170, 80), Region.DOUBLE_SUPPORT_SAFE: (60, 120, 230),
    Region.COG_PATH: (240, 170, 20), Region.OUTSIDE: (230, 40, 40),
}
OTHER_REGION_COLOR = (128, 128, 128)
#: Text log level of each strategy change: a strategy beyond the ankles is worth a look.
STRATEGY_LEVEL = {Strategy.WALK: "INFO", Strategy.HOLD: "WARN", Strategy.ANKLE: "INFO", Strategy.HIP: "WARN",
                  Strategy.STEP: "WARN"}
SHAPE_KINDS = ("box", "capsule", "sphere")


def log_shapes(rec: rr.RecordingStream, robot: str, model: RobotModel) -> None:
    """Every body's geoms, static, in the body's frame."""
    for body, shapes in model.bodies.items():
        path = L.body_geoms(robot, body)
        for kind in SHAPE_KINDS:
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
            rec.log(f"{path}/{kind}", arch, static=True)


def log_styles(rec: rr.RecordingStream, robot: str, joint_names: Sequence[str]) -> None:
    """Static colours and sizes of the per-tick entities (their rows carry only positions)."""
    r = robot
    styles = [(L.zmp(r, L.REFERENCE), COLORS["zmp_ref"], 0.012), (L.capture_point(r), COLORS["cp"], 0.014),
              (L.zmp(r, L.MEASURED), None, 0.016)]
    for path, color, radius in styles:
        kw = {} if color is None else {"colors": [color]}
        rec.log(path, rr.Points3D.from_fields(radii=[radius], **kw), static=True)
    rec.log(L.com(r), rr.Points3D.from_fields(radii=[0.02], colors=[COLORS["com"]]), static=True)
    rec.log(L.support_polygon(r), rr.LineStrips3D.from_fields(colors=[COLORS["support"]], radii=[0.003]),
            static=True)
    for axis in ("x", "y"):
        for which, color in ((L.MEASURED, COLORS["zmp"]), (L.REFERENCE, COLORS["zmp_ref"])):
            rec.log(L.zmp_plot(axis, which), rr.SeriesLines(colors=[color], names=[f"ZMP {axis} {which}"]),
                    static=True)
        rec.log(L.capture_point_plot(axis), rr.SeriesLines(colors=[COLORS["cp"]], names=[f"CP {axis}"]),
                static=True)
    for name in joint_names:
        rec.log(L.joint(name), rr.SeriesLines(names=[f"{name} {s}" for s in L.JOINT_SERIES], widths=[1.5, 0.8]),
                static=True)
