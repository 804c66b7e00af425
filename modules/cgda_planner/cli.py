"""`cgda plan …`: drive a running planner: execute with a progress bar, learn, actions, job, cancel.

    cgda plan execute PAINT --strategy iet --optimizer cmaes --seed 2     # waits, shows progress
    cgda plan learn CLEAN demos/clean/                 # DMF + generalization of a recorded folder
    cgda plan job | cgda plan cancel | cgda plan actions

Heavy imports stay inside the commands so that `cgda --help` stays fast. The exit code of
`execute` is the job's: 0 success, 3 criterion not met, 1 failed or cancelled, 2 no planner.
"""
from __future__ import annotations

import json
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Annotated, Any, Optional

import typer

Connect = Annotated[Optional[str], typer.Option(
    "--connect", help="router endpoint(s) (env CGDA_CONNECT; default tcp/127.0.0.1:7447)", show_default=False)]
Namespace = Annotated[Optional[str], typer.Option(
    "--namespace", help="Zenoh namespace of the experiment (env CGDA_NAMESPACE)", show_default=False)]

plan = typer.Typer(no_args_is_help=True, help="Drive the CGDA planner: execute, learn, job, cancel.")


@contextmanager
def _planner(connect: str | None, namespace: str | None, timeout: float = 10.0) -> Iterator[Any]:
    """The planner's client for one command; a refusal or no answer ends the tool with its code."""
    from shared.bus import NoAnswer, RpcError
    from shared.contracts.planner import PlannerClient
    from shared.tool import Outcome, client_node, client_settings, fail

    with client_node("cgda-plan", client_settings(connect, namespace)) as node:
        try:
            yield PlannerClient(node, timeout=timeout)
        except RpcError as exc:
            raise fail(str(exc), Outcome.NO_ANSWER if isinstance(exc, NoAnswer) else Outcome.FAIL) from None


@plan.command("execute")
def execute(
    action: Annotated[str, typer.Argument(help="an action in the planner's library")],
    strategy: Annotated[str, typer.Option(help="full | individual | iet")] = "iet",
    optimizer: Annotated[str, typer.Option(help="ga (the thesis's) | cmaes")] = "cmaes",
    arm: Annotated[str, typer.Option(help="the part that acts")] = "rightArm",
    joints: Annotated[str, typer.Option(help="joint indices evolved, comma-separated")] = "0,1,3",
    seed: Annotated[int, typer.Option()] = 0,
    epsilon: Annotated[float, typer.Option(help="ε stop of each point's evolution")] = 20.0,
    perform: Annotated[bool, typer.Option(help="stream the winner to the (simulated) robot")] = True,
    wait: Annotated[bool, typer.Option(help="follow the job's progress until it ends")] = True,
    connect: Connect = None,
    namespace: Namespace = None,
) -> None:
    """Evolve ACTION in simulation, perform it, and show the progress until the report is written."""
    try:
        joint_list = [int(j) for j in joints.split(",") if j.strip()]
    except ValueError:
        raise typer.BadParameter(f"joints must be integers separated by commas, got {joints!r}") from None
    with _planner(connect, namespace) as planner:
        progress = planner.progress()
        started = planner.execute(action, strategy=strategy, optimizer=optimizer, arm=arm, joints=joint_list,
                                  seed=seed, epsilon=epsilon, perform=perform)
        typer.echo(f"job {started['job']}: run folder {started['run']}")
        if not wait:
            return
        final = follow(progress, started["job"])
    typer.echo(final.text)
    raise typer.Exit(final.exit_code if final.exit_code is not None else 1)


def follow(progress: Any, job: str) -> Any:
    """Shows point i of N, generation, evaluations and best fitness as a bar until the job ends."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    columns = (TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(), TextColumn("{task.fields[info]}"),
               TimeElapsedColumn())
    with Progress(*columns) as bar:
        task = bar.add_task("points", total=None, info="")
        while True:
            msg = progress.recv(timeout=1.0)
            if msg is None or msg.job != job:
                continue
            bar.update(task, total=msg.points or None, completed=msg.point, description=msg.state,
                       info=f"gen {msg.generation}  evals {msg.evaluations}  best {msg.best_fitness:.4g}")
            if msg.state in ("done", "failed", "cancelled"):
                return msg


@plan.command("learn")
def learn(name: Annotated[str, typer.Argument(help="action name")],
          files: Annotated[list[str], typer.Argument(
              help="demonstration files or folders, on the planner's host: a recorded folder "
                   "(<dir>/<action>/<NNN>/<key>/data.log) gives its data.log files, one per demonstration")],
          connect: Connect = None, namespace: Namespace = None) -> None:
    """DMF and generalization of demonstrations into the planner's library, as `cgda learn` does them."""
    with _planner(connect, namespace, timeout=60.0) as planner:
        typer.echo(json.dumps(planner.learn(name, files), indent=1))


@plan.command("actions")
def actions(connect: Connect = None, namespace: Namespace = None) -> None:
    """The actions in the planner's library."""
    with _planner(connect, namespace) as planner:
        for name in planner.actions():
            typer.echo(name)


@plan.command("job")
def job(connect: Connect = None, namespace: Namespace = None) -> None:
    """The current (or last) job and its progress, as JSON."""
    with _planner(connect, namespace) as planner:
        typer.echo(json.dumps(planner.job(), indent=1))


@plan.command("cancel")
def cancel(connect: Connect = None, namespace: Namespace = None) -> None:
    """Stop the running job; its checkpoint stays, so the same `execute` resumes it."""
    with _planner(connect, namespace) as planner:
        typer.echo(planner.cancel())
