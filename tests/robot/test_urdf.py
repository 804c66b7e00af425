"""The committed URDFs are fresh generations, with TEO's joints, limits, links and inertials."""
from __future__ import annotations

import shutil
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from modules.cli import app as cgda
from shared.robot import Robot, load_robot, robots_dir
from shared.robot.urdf import is_current, link_name, to_urdf

from .conftest import dart_skeleton


@pytest.mark.parametrize("name", ["teo", "planar3"])
def test_committed_urdf_equals_fresh_generation(name: str) -> None:
    robot = load_robot(name)
    assert robot.urdf_path is not None and robot.urdf_path.is_file()
    assert robot.urdf_path.read_text() == to_urdf(robot), f"run `cgda robot urdf {name}`"


def test_teo_urdf_structure(teo: Robot) -> None:
    root = ET.fromstring(to_urdf(teo))
    joints = {j.get("name"): j for j in root.iter("joint")}
    links = {link.get("name"): link for link in root.iter("link")}
    for arm in teo.parts.values():
        for joint in arm.joints:
            el = joints[joint.name]
            assert el.get("type") == "revolute"
            limit = el.find("limit")
            assert float(limit.get("lower")) == pytest.approx(np.radians(joint.lower))
            assert float(limit.get("upper")) == pytest.approx(np.radians(joint.upper))
            assert float(limit.get("velocity")) == pytest.approx(np.radians(50.0))
            assert float(limit.get("effort")) == pytest.approx(joint.max_torque)
            assert float(links[link_name(joint)].find("inertial/mass").get("value")) > 0.1
            assert links[link_name(joint)].find("visual/geometry") is not None
            assert links[link_name(joint)].find("collision/geometry") is not None
        assert arm.tool_link in links
        assert joints[f"{arm.tool_link}_joint"].find("parent").get("link") == link_name(arm.joints[-1])
    # each link has an inertial; URDF links without one would weigh 1 kg in DART
    assert all(link.find("inertial") is not None for link in root.iter("link"))


def test_teo_urdf_in_dart(teo: Robot) -> None:
    skel = dart_skeleton(teo)
    assert skel.getNumDofs() == 12
    assert skel.getMass() == pytest.approx(2.5 + 15.23545 + 3.0 + 2 * 6.80149, abs=0.01)
    j = skel.getJoint("FrontalLeftShoulder")
    assert j.getPositionLowerLimit(0) == pytest.approx(np.radians(-96.8))
    assert j.getCoulombFriction(0) == pytest.approx(teo.part("leftArm").joints[0].friction.coulomb)
    assert j.getDampingCoefficient(0) == pytest.approx(teo.part("leftArm").joints[0].friction.viscous)


def test_planar3_urdf_in_dart(planar3: Robot) -> None:
    skel = dart_skeleton(planar3)
    assert [skel.getDof(i).getName() for i in range(skel.getNumDofs())] == ["Shoulder", "Elbow", "Wrist"]
    tool = skel.getBodyNode("armTool")
    skel.setPositions(np.radians([90.0, 0.0, 0.0]))
    assert np.allclose(tool.getWorldTransform().translation(), [0.0, 0.0, 1.45], atol=1e-9)


def _cli(*args: str) -> tuple[int, str]:
    result = CliRunner().invoke(cgda, list(args))
    return result.exit_code, result.output


def test_cli_check_and_regenerate(tmp_path: Path) -> None:
    folder = tmp_path / "planar3"
    shutil.copytree(robots_dir() / "planar3", folder)
    assert _cli("robot", "urdf", str(folder), "--check")[0] == 0
    urdf = folder / "planar3.urdf"
    urdf.write_text(urdf.read_text().replace('name="Elbow"', 'name="Knee"'))
    code, out = _cli("robot", "urdf", str(folder), "--check")
    assert code == 1 and "STALE" in out
    assert _cli("robot", "urdf", str(folder))[0] == 0
    assert is_current(load_robot(folder))


def test_cli_fk_prints_the_tool_pose() -> None:
    code, out = _cli("robot", "fk", "teo", "rightArm", "0", "0", "0", "0", "0", "0")
    assert code == 0
    x = [float(v) for v in out.splitlines()[0].split()]
    assert np.allclose(x[:3], [0.0, -0.3469, -0.2333], atol=1e-3)
    code, out = _cli("robot", "fk", "teo", "rightArm", "-10", "0", "0", "0", "0", "0")
    assert code == 0 and float(out.split()[0]) > 0.03           # the hand swings forward
    code, out = _cli("robot", "fk", "teo", "rightArm", "0", "0")
    assert code != 0 and "has 6 joints" in out
