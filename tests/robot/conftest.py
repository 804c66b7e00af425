"""Fixtures for the robot-model tests: the shipped robots and their URDFs loaded in DART."""
from __future__ import annotations

import dartpy as dart
import pytest

from shared.robot import Robot, load_robot
from shared.robot.urdf import to_urdf


def dart_skeleton(robot: Robot) -> dart.dynamics.Skeleton:
    """The robot's generated URDF parsed by DART with a fixed root, as the simulator loads it."""
    loader = dart.utils.DartLoader()
    opts = dart.utils.DartLoaderOptions()
    opts.mDefaultRootJointType = dart.utils.DartLoaderRootJointType.FIXED
    loader.setOptions(opts)
    skel = loader.parseSkeletonString(to_urdf(robot), "")
    assert skel is not None, f"DART could not parse the URDF of {robot.name}"
    return skel


@pytest.fixture(scope="module")
def teo() -> Robot:
    return load_robot("teo")


@pytest.fixture(scope="module")
def planar3() -> Robot:
    return load_robot("planar3")
