"""The robot's shapes from its model description (the sim's ``pushlab/<robot>/model`` reply).

The MJCF is read with ElementTree (no MuJoCo in the recorder): every box, capsule and sphere geom
of every named body, in that body's frame, with its colour. Without a reply the recorder falls
back to the shipped model (``pushlab.robot.model_xml_path``).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field

DEFAULT_RGBA = (0.7, 0.7, 0.75, 1.0)


@dataclass(frozen=True)
class Shape:
    """One geom in its body's frame; ``quat`` is (x, y, z, w) as Rerun wants it."""

    name: str
    kind: str  # box | capsule | sphere
    pos: tuple[float, float, float]
    quat: tuple[float, float, float, float]
    size: tuple[float, ...]  # box: half sizes; capsule: (radius, length); sphere: (radius,)
    rgba: tuple[float, float, float, float] = DEFAULT_RGBA


@dataclass
class RobotModel:
    """Shapes by body name, and the joint names the model reply announced."""

    bodies: dict[str, list[Shape]] = field(default_factory=dict)
    joint_names: list[str] = field(default_factory=list)


def _floats(text: str | None, default: tuple[float, ...]) -> tuple[float, ...]:
    return tuple(float(v) for v in text.split()) if text else default


def _quat_wxyz_to_xyzw(q: tuple[float, ...]) -> tuple[float, float, float, float]:
    w, x, y, z = q
    n = math.sqrt(w * w + x * x + y * y + z * z) or 1.0
    return (x / n, y / n, z / n, w / n)


def quat_z_to(d: tuple[float, float, float]) -> tuple[float, float, float, float]:
    """The (x, y, z, w) rotation taking +z onto direction ``d``."""
    n = math.sqrt(sum(c * c for c in d))
    if n == 0.0:
        return (0.0, 0.0, 0.0, 1.0)
    x, y, z = (c / n for c in d)
    if z < -1.0 + 1e-9:
        return (1.0, 0.0, 0.0, 0.0)  # half turn about x
    # axis = z_hat x d = (-y, x, 0), angle from cos = z: q = (axis sin(a/2), cos(a/2))
    w = math.sqrt((1.0 + z) / 2.0)
    s = 1.0 / (2.0 * w)
    return (-y * s, x * s, 0.0, w)


def _rotate(q: tuple[float, float, float, float], v: tuple[float, float, float]) -> tuple[float, float, float]:
    x, y, z, w = q
    # v' = v + 2 w (u x v) + 2 u x (u x v), u = (x, y, z)
    ux = (y * v[2] - z * v[1], z * v[0] - x * v[2], x * v[1] - y * v[0])
    uux = (y * ux[2] - z * ux[1], z * ux[0] - x * ux[2], x * ux[1] - y * ux[0])
    return tuple(v[i] + 2.0 * w * ux[i] + 2.0 * uux[i] for i in range(3))  # type: ignore[return-value]


def _class_rgba(root: ET.Element) -> dict[str, tuple[float, ...]]:
    out: dict[str, tuple[float, ...]] = {}
    for d in root.iter("default"):
        g = d.find("geom")
        if g is not None and g.get("rgba"):
            out[d.get("class", "main")] = _floats(g.get("rgba"), DEFAULT_RGBA)
    return out


def _shape(geom: ET.Element, rgba_by_class: dict[str, tuple[float, ...]]) -> Shape | None:
    kind = geom.get("type", "sphere")
    rgba = _floats(geom.get("rgba"), rgba_by_class.get(geom.get("class", ""), rgba_by_class.get("main", DEFAULT_RGBA)))
    name = geom.get("name", kind)
    size = _floats(geom.get("size"), (0.0,))
    quat = _quat_wxyz_to_xyzw(_floats(geom.get("quat"), (1.0, 0.0, 0.0, 0.0)))
    pos = _floats(geom.get("pos"), (0.0, 0.0, 0.0))
    if kind == "box":
        return Shape(name, "box", pos, quat, size[:3], rgba)  # type: ignore[arg-type]
    if kind == "sphere":
        return Shape(name, "sphere", pos, quat, size[:1], rgba)  # type: ignore[arg-type]
    if kind == "capsule":
        if geom.get("fromto"):
            f = _floats(geom.get("fromto"), ())
            a, b = f[:3], f[3:6]
            d = (b[0] - a[0], b[1] - a[1], b[2] - a[2])
            length = math.sqrt(sum(c * c for c in d))
            return Shape(name, "capsule", a, quat_z_to(d), (size[0], length), rgba)  # type: ignore[arg-type]
        half = size[1] if len(size) > 1 else 0.0
        start = _rotate(quat, (0.0, 0.0, -half))
        p0 = (pos[0] + start[0], pos[1] + start[1], pos[2] + start[2])
        return Shape(name, "capsule", p0, quat, (size[0], 2.0 * half), rgba)
    return None  # planes, meshes: not drawn


def parse_mjcf(xml: str, joint_names: list[str] | None = None) -> RobotModel:
    """Shapes of every named body of an MJCF document (the floor and unnamed bodies are skipped)."""
    root = ET.fromstring(xml)
    rgba_by_class = _class_rgba(root)
    model = RobotModel(joint_names=list(joint_names or []))
    for b in root.iter("body"):
        name = b.get("name")
        if not name:
            continue
        shapes = [s for g in b.findall("geom") if (s := _shape(g, rgba_by_class)) is not None]
        if shapes:
            model.bodies[name] = shapes
        if joint_names is None:
            model.joint_names += [j.get("name", "") for j in b.findall("joint")]
    return model


def from_reply(body: dict) -> RobotModel:
    """A ``pushlab.model/1`` reply (``format: mjcf``, ``xml``, ``joint_names``)."""
    if body.get("format") != "mjcf" or not isinstance(body.get("xml"), str):
        raise ValueError(f"unsupported model description (format {body.get('format')!r})")
    return parse_mjcf(body["xml"], body.get("joint_names"))


def shipped() -> RobotModel:
    """The model shipped with pushlab (used when the sim's model queryable does not answer)."""
    from pushlab.robot import JOINT_NAMES, model_xml_path

    with open(model_xml_path()) as f:
        return parse_mjcf(f.read(), list(JOINT_NAMES))
