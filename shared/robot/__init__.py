"""Robot descriptions (`robots/<name>/robot.yaml`) and their kinematics.

    robot = load_robot("teo")
    arm = robot.part("leftArm")
    T = fk(arm, [0, 0, 0, 0, 0, 0])          # 4×4 tool pose in the root frame
"""
from typing import Any

from .loader import RobotFileError, dh_matrix, load_robot, robots_dir
from .model import Body, DHLink, Drive, Friction, Inertial, Joint, Part, Robot, Shape

_KINEMATICS = {"IKResult", "fk", "fk_batch", "ik", "jacobian", "link_frames", "matrix_to_pose", "pose_error",
               "pose_to_matrix"}


def __getattr__(name: str) -> Any:
    """Kinematics load on first use: they need scipy, which `cgda robot --help` should not import."""
    if name in _KINEMATICS:
        from . import kinematics
        return getattr(kinematics, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

__all__ = [
    "Body", "DHLink", "Drive", "Friction", "IKResult", "Inertial", "Joint", "Part", "Robot", "RobotFileError",
    "Shape", "dh_matrix", "fk", "fk_batch", "ik", "jacobian", "link_frames", "load_robot", "matrix_to_pose",
    "pose_error", "pose_to_matrix", "robots_dir",
]
