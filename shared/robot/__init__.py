"""Robot descriptions (`robots/<name>/robot.yaml`) and their kinematics.

    robot = load_robot("teo")
    arm = robot.part("leftArm")
    T = fk(arm, [0, 0, 0, 0, 0, 0])          # 4×4 tool pose in the root frame
"""
from .kinematics import IKResult, fk, fk_batch, ik, jacobian, link_frames, matrix_to_pose, pose_error, pose_to_matrix
from .loader import RobotFileError, dh_matrix, load_robot, robots_dir
from .model import Body, DHLink, Drive, Friction, Inertial, Joint, Part, Robot, Shape

__all__ = [
    "Body", "DHLink", "Drive", "Friction", "IKResult", "Inertial", "Joint", "Part", "Robot", "RobotFileError",
    "Shape", "dh_matrix", "fk", "fk_batch", "ik", "jacobian", "link_frames", "load_robot", "matrix_to_pose",
    "pose_error", "pose_to_matrix", "robots_dir",
]
