"""The live DART world: URDF kinematics, drive setpoints, limits, friction, painting, objects."""
import numpy as np
import pytest

from shared.sim.world import CommandError, SimWorld
from shared.robot import fk

from .conftest import config_near, settle


def test_urdf_in_dart_matches_the_dh_chain(paint_world: SimWorld, teo) -> None:
    rng = np.random.default_rng(7)
    for name, part in teo.parts.items():
        d = paint_world.part(name)
        for q in rng.uniform(part.lower, part.upper, (100, part.dof)):
            paint_world.skel.setPositions(d.dofs, np.radians(q))
            assert np.linalg.norm(paint_world.tool_point(name) - fk(part, q)[:3, 3]) < 1e-3
    paint_world.reset()
    np.testing.assert_allclose(paint_world.tool_point("leftArm"), [0, 0.3469, -0.2333], atol=1e-3)
    np.testing.assert_allclose(paint_world.tool_point("rightArm"), [0, -0.3469, -0.2333], atol=1e-3)


def test_position_setpoint_reached_within_half_degree_in_two_seconds(paint_world: SimWorld) -> None:
    target = np.array([-40.0, -30.0, 20.0, 50.0, -30.0, 20.0])
    paint_world.command("rightArm", "pos", target)
    paint_world.step(2000)
    assert np.abs(paint_world.positions("rightArm") - target).max() < 0.5
    pos, vel, tau, modes = paint_world.joint_state("rightArm")
    assert modes == ["pos"] * 6 and np.abs(vel).max() < 1.0
    assert np.abs(tau[:4]).max() > 0.5                  # holding the arm against gravity costs torque
    assert np.abs(paint_world.positions("leftArm")).max() < 0.5   # the other arm held its pose


def test_velocity_into_a_limit_stops_at_the_limit(paint_world: SimWorld) -> None:
    upper = paint_world.part("leftArm").part.upper[1]
    paint_world.command("leftArm", "vel", np.array([50.0]), joints=[1])
    paint_world.step(2500)                              # 50 °/s for 2.5 s would pass 76.5° otherwise
    assert paint_world.positions("leftArm")[1] <= upper + 0.5
    assert paint_world.positions("leftArm")[1] > upper - 2.0


def test_torque_mode_moves_and_friction_resists(paint_world: SimWorld) -> None:
    # the wrist's Coulomb friction (7.9 N·m) exceeds a small torque, which must not move it
    paint_world.command("leftArm", "torq", np.array([2.0]), joints=[4])
    paint_world.step(300)
    assert abs(paint_world.positions("leftArm")[4]) < 0.5
    paint_world.command("leftArm", "torq", np.array([30.0]), joints=[4])
    paint_world.step(300)
    assert paint_world.positions("leftArm")[4] > 5.0


@pytest.mark.parametrize("part, mode, values, joints, match", [
    ("leftArm", "pos", [np.nan] * 6, None, "non-finite"),
    ("leftArm", "pos", [0, 0, 0, 0, 0, 200.0], None, "FrontalLeftWrist.*outside"),
    ("leftArm", "pos", [1.0, 2.0], None, "2 values for 6 joints"),
    ("leftArm", "vel", [80.0], [0], "outside"),
    ("leftArm", "pos", [1.0], [6], "indices"),
    ("leftArm", "posd", [1.0], [0], "unknown mode"),
    ("leftLeg", "pos", [1.0], [0], "unknown part"),
])
def test_bad_commands_are_refused_and_move_nothing(paint_world: SimWorld, part, mode, values,
                                                   joints, match) -> None:
    before = paint_world.skel.getPositions().copy()
    with pytest.raises(CommandError, match=match):
        paint_world.command(part, mode, np.array(values), joints)
    paint_world.step(200)
    np.testing.assert_allclose(paint_world.skel.getPositions(), before, atol=1e-4)


def test_sweeping_the_tool_across_a_square_paints_it_once_and_reset_clears(paint_world, teo) -> None:
    wall = paint_world.wall
    square = 5                                          # row 1, column 1
    arm = teo.part("rightArm")
    mid = config_near(arm, wall.centres[square] - [0.05, 0, 0])
    away = mid.copy()
    away[0] = np.clip(mid[0] - 40, arm.lower[0], arm.upper[0])
    assert wall.order == []                             # nothing is near the wall at rest
    for target in (away, mid, away):                    # across the square and back
        settle(paint_world, "rightArm", target, 4.0)
    assert wall.order.count(square) == 1
    first_pass = list(wall.order)
    for target in (mid, away):                          # sweeping again paints nothing new
        settle(paint_world, "rightArm", target, 4.0)
    assert wall.order == first_pass
    assert wall.percent == 100.0 * len(first_pass) / 16
    blue = [p for p in paint_world.primitives() if p.colour == (0, 0, 255)]
    assert len(blue) == len(first_pass)                 # painted squares are drawn blue
    paint_world.reset()
    assert wall.order == [] and wall.percent == 0.0
    assert not [p for p in paint_world.primitives() if p.colour == (0, 0, 255)]


def test_objects_attach_detach_and_poses(paint_world: SimWorld) -> None:
    np.testing.assert_allclose(paint_world.pose("marker"), held_at(paint_world, "rightArm"), atol=1e-9)
    paint_world.command("rightArm", "pos", np.array([-30.0, 0, 0, 30.0, 0, 0]))
    paint_world.step(1000)
    np.testing.assert_allclose(paint_world.pose("marker"), held_at(paint_world, "rightArm"), atol=1e-9)
    with pytest.raises(CommandError, match="held by rightArm"):
        paint_world.set_pose("marker", [0.5, 0, 0.5])
    paint_world.detach("marker")
    here = paint_world.pose("marker").copy()
    paint_world.command("rightArm", "pos", np.zeros(6))
    paint_world.step(1000)
    np.testing.assert_allclose(paint_world.pose("marker"), here)
    paint_world.set_pose("marker", [0.5, 0.1, 0.4])
    np.testing.assert_allclose(paint_world.pose("marker"), [0.5, 0.1, 0.4])
    paint_world.attach("marker", "leftArm")
    np.testing.assert_allclose(paint_world.pose("marker"), held_at(paint_world, "leftArm"), atol=1e-9)
    for bad in (lambda: paint_world.attach("marker", "rightArm"), lambda: paint_world.detach("nope"),
                lambda: paint_world.attach("marker", "leftLeg"),
                lambda: paint_world.set_pose("marker", [np.nan, 0, 0])):
        with pytest.raises(CommandError):
            bad()


def held_at(world: SimWorld, part: str) -> np.ndarray:
    """The marker's grip point: 3 cm along the tool's z axis (paint_wall.yaml)."""
    return world.part(part).tool.getWorldTransform().multiply(np.array([0.0, 0.0, 0.03]))
