"""`cgda robot …`: regenerate or check a robot's URDF, and evaluate forward kinematics."""
from __future__ import annotations

import typer

robot_app = typer.Typer(no_args_is_help=True, help="Robot descriptions: URDF generation and kinematics.")


@robot_app.command("urdf")
def urdf_command(
    name: list[str] = typer.Argument(None, help="Robot names (folders of robots/); all robots when omitted."),
    check: bool = typer.Option(False, "--check", help="Only verify that the committed URDF is up to date."),
) -> None:
    """Writes robots/<name>/<name>.urdf from robot.yaml (or, with --check, fails if it is stale)."""
    from . import load_robot, robots_dir
    from .urdf import is_current, write_urdf

    names = name or sorted(d.name for d in robots_dir().iterdir() if (d / "robot.yaml").is_file())
    stale = []
    for n in names:
        robot = load_robot(n)
        if check:
            ok = is_current(robot)
            typer.echo(f"{robot.urdf_path}: {'up to date' if ok else 'STALE (run `cgda robot urdf ' + n + '`)'}")
            if not ok:
                stale.append(n)
        else:
            typer.echo(f"wrote {write_urdf(robot)}")
    if stale:
        raise typer.Exit(1)


@robot_app.command("fk", context_settings={"ignore_unknown_options": True})   # lets q start with "-10"
def fk_command(
    name: str = typer.Argument(..., help="Robot name, e.g. teo."),
    part: str = typer.Argument(..., help="Part, e.g. leftArm."),
    q: list[float] = typer.Argument(..., help="Joint values in degrees, in control-board order."),
) -> None:
    """Prints the tool pose `x y z rx ry rz` (m, scaled axis-angle rad) and its 4×4."""
    import numpy as np

    from . import fk, load_robot, matrix_to_pose

    p = load_robot(name).part(part)
    if len(q) != p.dof:
        raise typer.BadParameter(f"{part} has {p.dof} joints {list(p.joint_names)}, got {len(q)} values")
    outside = [f"{j.name}={v} not in [{j.lower}, {j.upper}]" for j, v in zip(p.joints, q) if not j.within(v)]
    if outside:
        typer.echo("warning: outside the soft limits: " + "; ".join(outside), err=True)
    T = fk(p, np.array(q))
    typer.echo(" ".join(f"{v:.6f}" for v in matrix_to_pose(T)))
    typer.echo(np.array2string(T, precision=6, suppress_small=True))
