"""URDF generated from a robot description, so the simulator and the controller share one model.

Each arm joint becomes a revolute joint named as on the robot, rotating about z of a link
frame placed on its axis (DH frame i−1 turned by q_i); the constant part of each DH row
becomes the next joint's origin, and the last one plus HN the fixed `<part>Tool` link. URDF
lists joints in chain order, so DART's DOFs within a part follow the control-board order.
Link geometry is generated from the chain: a sphere at each joint, cylinders along the links.
"""
from __future__ import annotations

import warnings
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from .loader import dh_matrix
from .model import Inertial, Joint, Part, Robot, Shape

# Stands in for massless frames (tool point, camera): URDF links without <inertial> get 1 kg in DART.
_FRAME_MASS = 1e-4
_FRAME_INERTIA = 1e-9


def link_name(joint: Joint) -> str:
    """URDF link moved by `joint`, e.g. `FrontalLeftShoulder_link`."""
    return f"{joint.name}_link"


def _num(v: float) -> str:
    v = round(float(v), 10)
    return "0" if v == 0 else f"{v:.10g}"


def _vec(v: np.ndarray) -> str:
    return " ".join(_num(x) for x in v)


def _origin(parent: ET.Element, T: np.ndarray) -> None:
    with warnings.catch_warnings():      # at pitch ±90° scipy warns, and still returns angles that rebuild R
        warnings.simplefilter("ignore", UserWarning)
        rpy = Rotation.from_matrix(T[:3, :3]).as_euler("xyz")   # URDF rpy: R = Rz(y)·Ry(p)·Rx(r)
    ET.SubElement(parent, "origin", xyz=_vec(T[:3, 3]), rpy=_vec(rpy))


def _inertial(link: ET.Element, inertial: Inertial) -> None:
    el = ET.SubElement(link, "inertial")
    mass, I = inertial.mass, inertial.inertia
    if mass <= 0:
        mass, I = _FRAME_MASS, np.eye(3) * _FRAME_INERTIA
    ET.SubElement(el, "origin", xyz=_vec(inertial.com), rpy="0 0 0")
    ET.SubElement(el, "mass", value=_num(mass))
    ET.SubElement(el, "inertia", ixx=_num(I[0, 0]), ixy=_num(I[0, 1]), ixz=_num(I[0, 2]),
                  iyy=_num(I[1, 1]), iyz=_num(I[1, 2]), izz=_num(I[2, 2]))


def _shapes(link: ET.Element, shapes: list[Shape], material: str) -> None:
    for tag in ("visual", "collision"):
        for s in shapes:
            el = ET.SubElement(link, tag)
            _origin(el, s.pose)
            geom = ET.SubElement(el, "geometry")
            if s.kind == "box":
                ET.SubElement(geom, "box", size=_vec(s.size))
            elif s.kind == "cylinder":
                ET.SubElement(geom, "cylinder", radius=_num(s.size[0]), length=_num(s.size[1]))
            else:
                ET.SubElement(geom, "sphere", radius=_num(s.size[0]))
            if tag == "visual":
                ET.SubElement(el, "material", name=material)


def _segment(a: np.ndarray, b: np.ndarray, radius: float) -> Shape | None:
    """A cylinder from point a to point b (link frame), or None for a zero-length link."""
    axis = b - a
    length = float(np.linalg.norm(axis))
    if length < 1e-6:
        return None
    pose = np.eye(4)
    pose[:3, :3] = Rotation.align_vectors([axis / length], [[0.0, 0.0, 1.0]])[0].as_matrix()
    pose[:3, 3] = (a + b) / 2
    return Shape("cylinder", (radius, length), pose)


def _link_shapes(part: Part, i: int, C: np.ndarray) -> list[Shape]:
    """Sphere at joint i, cylinder to the next joint (C is the constant DH factor), and to the tool."""
    r = part.link_radius
    sphere = Shape("sphere", (r,))
    points = [np.zeros(3), C[:3, 3]] + ([(C @ part.tool)[:3, 3]] if i == part.dof - 1 else [])
    segs = [_segment(a, b, 0.8 * r) for a, b in zip(points, points[1:])]
    return [sphere] + [s for s in segs if s is not None]


def to_urdf(robot: Robot) -> str:
    """The URDF text of `robot`; deterministic, so a committed copy can be checked for staleness."""
    root = ET.Element("robot", name=robot.name)
    ET.SubElement(ET.SubElement(root, "material", name="body"), "color", rgba="0.25 0.25 0.28 1")
    ET.SubElement(ET.SubElement(root, "material", name="arm"), "color", rgba="0.79 0.82 0.93 1")
    poses = {}
    for b in robot.bodies:
        poses[b.name] = b.pose
        link = ET.SubElement(root, "link", name=b.name)
        _inertial(link, b.inertial)
        _shapes(link, list(b.shapes), "body")
        if b.parent is not None:
            j = ET.SubElement(root, "joint", name=f"{b.name}_joint", type="fixed")
            _origin(j, np.linalg.solve(poses[b.parent], b.pose))
            ET.SubElement(j, "parent", link=b.parent)
            ET.SubElement(j, "child", link=b.name)
    for part in robot.parts.values():
        parent, origin = part.parent, np.linalg.solve(poses[part.parent], part.base)
        for i, (joint, lk) in enumerate(zip(part.joints, part.links)):
            C = dh_matrix(lk.offset, lk.d, lk.a, lk.alpha)
            link = ET.SubElement(root, "link", name=link_name(joint))
            _inertial(link, lk.inertial)
            _shapes(link, _link_shapes(part, i, C), "arm")
            j = ET.SubElement(root, "joint", name=joint.name, type="revolute")
            _origin(j, origin)
            ET.SubElement(j, "parent", link=parent)
            ET.SubElement(j, "child", link=link_name(joint))
            ET.SubElement(j, "axis", xyz="0 0 1")
            ET.SubElement(j, "limit", lower=_num(np.radians(joint.lower)), upper=_num(np.radians(joint.upper)),
                          effort=_num(joint.max_torque), velocity=_num(np.radians(joint.max_velocity)))
            ET.SubElement(j, "dynamics", damping=_num(joint.friction.viscous), friction=_num(joint.friction.coulomb))
            parent, origin = link_name(joint), C
        tool = ET.SubElement(root, "link", name=part.tool_link)
        _inertial(tool, Inertial())
        j = ET.SubElement(root, "joint", name=f"{part.tool_link}_joint", type="fixed")
        _origin(j, origin @ part.tool)
        ET.SubElement(j, "parent", link=parent)
        ET.SubElement(j, "child", link=part.tool_link)
    ET.indent(root)
    header = f"<?xml version=\"1.0\"?>\n<!-- Generated from robots/{robot.name}/robot.yaml by `cgda robot urdf`; do not edit. -->\n"
    return header + ET.tostring(root, encoding="unicode") + "\n"


def write_urdf(robot: Robot, path: Path | None = None) -> Path:
    """Writes the URDF beside the robot's yaml (or to `path`) and returns where."""
    target = path or robot.urdf_path
    if target is None:
        raise ValueError(f"robot {robot.name!r} was not loaded from a file; give a path")
    target.write_text(to_urdf(robot), encoding="utf-8")
    return target


def is_current(robot: Robot, path: Path | None = None) -> bool:
    """True when the URDF on disk equals a fresh generation from robot.yaml."""
    target = path or robot.urdf_path
    return target is not None and target.is_file() and target.read_text(encoding="utf-8") == to_urdf(robot)
