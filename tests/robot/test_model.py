"""robot.yaml is read into the model with TEO's numbers, and bad files are refused clearly."""
from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from shared.robot import Robot, RobotFileError, load_robot, robots_dir


def test_teo_arms_in_yarp_order(teo: Robot) -> None:
    left, right = teo.part("leftArm"), teo.part("rightArm")
    assert left.joint_names == ("FrontalLeftShoulder", "SagittalLeftShoulder", "AxialLeftShoulder",
                                "FrontalLeftElbow", "AxialLeftWrist", "FrontalLeftWrist")
    assert right.joint_names == ("FrontalRightShoulder", "SagittalRightShoulder", "AxialRightShoulder",
                                 "FrontalRightElbow", "AxialRightWrist", "FrontalRightWrist")
    assert [j.drive.can_id for j in left.joints] == [21, 22, 23, 24, 25, 26]
    assert [j.drive.can_id for j in right.joints] == [15, 16, 17, 18, 19, 20]
    assert [j.drive.absolute_encoder_id for j in left.joints] == [121, 122, 123, 124, 125, 126]


def test_teo_limits_and_drives(teo: Robot) -> None:
    left, right = teo.part("leftArm"), teo.part("rightArm")
    assert np.allclose(left.lower, [-96.8, -23.9, -51.6, -101.1, -101.3, -113.3])
    assert np.allclose(right.upper, [106.0, 22.4, 57.0, 98.4, 99.6, 44.7])
    for arm in (left, right):
        assert [j.drive.gear_ratio for j in arm.joints] == [160, 160, 100, 160, 100, 100]
        assert [j.drive.peak_current for j in arm.joints] == [10, 10, 10, 10, 10, 3.2]
        assert all(j.max_velocity == 50.0 and j.drive.encoder_pulses == 4096 for j in arm.joints)
        assert all(j.friction.coulomb > 0 and j.friction.viscous > 0 for j in arm.joints)
    assert [j.drive.reverse for j in left.joints] == [False, False, True, False, True, False]
    assert [j.drive.reverse for j in right.joints] == [True, False, True, True, True, True]
    assert [j.drive.torque_constant for j in left.joints] == [0.0533, 0.0533, 0.101, 0.0533, 0.101, 0.0706]
    # peak joint torque = peak current · k · tr
    assert left.joints[0].max_torque == pytest.approx(10.0 * 0.0533 * 160)
    assert left.joints[0].within(0.0) and not left.joints[0].within(120.0) and not left.joints[0].within(np.nan)


def test_teo_dh_table_and_bodies(teo: Robot) -> None:
    arm = teo.part("leftArm")
    assert [(lk.offset, lk.d, lk.a, lk.alpha) for lk in arm.links] == [
        (0, 0, 0, -90), (-90, 0, 0, -90), (-90, -0.32901, 0, -90),
        (0, 0, 0, 90), (0, -0.215, 0, -90), (-90, 0, -0.09, 0)]
    assert [lk.mass for lk in arm.links] == [0, 0, 1.750625, 0, 2.396, 0.3]
    assert sum(lk.inertial.mass for lk in arm.links) == pytest.approx(2 + 1 + 1 + 1 + 0.63149 + 1.17)
    # the upper-arm centre of mass sits between shoulder and elbow, on the joint axis' side of the arm
    upper = arm.links[2].inertial
    assert -0.329 < upper.com[2] < 0 and np.allclose(upper.inertia, upper.inertia.T)
    assert [b.name for b in teo.bodies] == ["RootWaist", "Trunk", "Head", "xtion"]
    assert teo.root == "RootWaist" and arm.parent == "Trunk" and arm.tool_link == "leftArmTool"


def test_unknown_robot_lists_known_ones() -> None:
    with pytest.raises(FileNotFoundError, match="planar3.*teo|teo.*planar3"):
        load_robot("nosuchrobot")


def _edited(tmp_path: Path, old: str, new: str) -> Path:
    src = robots_dir() / "teo" / "robot.yaml"
    text = src.read_text()
    assert old in text, old
    dst = tmp_path / "teo" / "robot.yaml"
    dst.parent.mkdir()
    dst.write_text(text.replace(old, new, 1))
    return dst


def _line_of(path: Path, needle: str) -> int:
    return next(i for i, line in enumerate(path.read_text().splitlines(), 1) if needle in line)


@pytest.mark.parametrize("old, new, field, message", [
    ("limits: [-23.9, 76.5]", "limits: [76.5, -23.9]", "parts.leftArm.joints[1].limits", "lower < upper"),
    ("limits: [-23.9, 76.5]", "limits: [-23.9, .nan]", "parts.leftArm.joints[1].limits[1]", "finite"),
    ("can_id: 24,", "can_id: \"24\",", "parts.leftArm.joints[3].drive.can_id", "integer"),
    ("can_id: 24,", "can_id: 240,", "parts.leftArm.joints[3].drive.can_id", "less than or equal to 127"),
    ("alpha: 90.0, mass: 0.0}", "alpha: 90.0, mas: 0.0}", "parts.leftArm.joints[3].dh.mas", "unknown field"),
    ("      - [0.0, 0.0, 1.0, 0.3469]", "      - [0.0, 0.0, 2.0, 0.3469]", "parts.leftArm.base", "not a rotation"),
    ("      - [0.0, 0.0, 1.0, 0.3469]", "      - [0.0, 0.0, 0.3469]", "parts.leftArm.base[1][3]", "Field required"),
    ("    parent: Trunk\n    link_radius: 0.045\n    base:                            # H0\n",
     "    parent: Torso\n    link_radius: 0.045\n    base:                            # H0\n", "(top level)", "'Torso' is not a body"),
])
def test_bad_field_names_file_line_and_field(tmp_path: Path, old: str, new: str, field: str, message: str) -> None:
    path = _edited(tmp_path, old, new)
    with pytest.raises(RobotFileError) as info:
        load_robot(path)
    text = str(info.value)
    assert str(path) in text and field in text and message in text, text


def test_error_points_at_the_offending_line(tmp_path: Path) -> None:
    path = _edited(tmp_path, "limits: [-101.1, 96.8]", "limits: [-101.1]")
    with pytest.raises(RobotFileError) as info:
        load_robot(path)
    assert f"{path}:{_line_of(path, 'limits: [-101.1]')}: parts.leftArm.joints[3].limits" in str(info.value)


def test_malformed_and_truncated_yaml(tmp_path: Path) -> None:
    text = (robots_dir() / "teo" / "robot.yaml").read_text()
    bad = tmp_path / "robot.yaml"
    bad.write_text(text.replace("limits: [-23.9, 76.5]", "limits: [-23.9, 76.5"))
    with pytest.raises(RobotFileError, match=r"robot\.yaml:\d+: not valid YAML"):
        load_robot(bad)
    bad.write_text(text[: text.index("    link_radius", text.index("  rightArm:"))])   # cut inside the right arm
    with pytest.raises(RobotFileError, match=r"parts\.rightArm\.(base|tool|joints)"):
        load_robot(bad)


def test_unphysical_inertia_is_refused(tmp_path: Path) -> None:
    path = _edited(tmp_path, "inertia: [0.002590029, 0.00262307, 0.000446024, 0.0, 0.0, 0.0]",
                   "inertia: [0.02590029, 0.00262307, 0.000446024, 0.0, 0.0, 0.0]")
    with pytest.raises(RobotFileError, match=r"joints\[3\]\.body.*triangle inequality"):
        load_robot(path)


def test_robot_loads_from_a_copied_folder(tmp_path: Path) -> None:
    shutil.copytree(robots_dir() / "planar3", tmp_path / "planar3")
    robot = load_robot(tmp_path / "planar3")
    assert robot.urdf_path == (tmp_path / "planar3" / "planar3.urdf").resolve()
    assert robot.part("arm").dof == 3
