"""`cgda console`, `cgda echo`, `cgda hz`, `cgda pub`, `cgda estop`: the operator's tools on a live system.

Heavy imports stay inside the commands so that `cgda --help` stays fast.
"""
from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated, Optional

import typer

Connect = Annotated[Optional[str], typer.Option(
    "--connect", help="router endpoint(s), comma-separated (env CGDA_CONNECT; default tcp/127.0.0.1:7447)",
    show_default=False)]
Namespace = Annotated[Optional[str], typer.Option(
    "--namespace", help="Zenoh namespace of the experiment (env CGDA_NAMESPACE)", show_default=False)]
Prefix = Annotated[Optional[str], typer.Option(
    "--prefix", help="key prefix of the boards the estop applies to (env CGDA_PREFIX; default teoSim)",
    show_default=False)]


def _key(text: str, what: str) -> str:
    from shared.bus import InvalidKey, validate_key
    try:
        return validate_key(text, what)
    except InvalidKey as exc:
        raise typer.BadParameter(str(exc)) from None


def console(
    target: Annotated[str, typer.Argument(help="module or device key without /rpc: teoSim/leftArm, "
                                               "teoSim/leftArm/CartesianControl, dart_sim")],
    connect: Connect = None,
    namespace: Namespace = None,
    command: Annotated[Optional[list[str]], typer.Option(
        "-c", "--command", help="run this command and exit (repeatable; ';' separates several)",
        show_default=False)] = None,
    timeout: Annotated[float, typer.Option(min=0.01, help="seconds to wait for each reply")] = 2.0,
    prefix: Prefix = None,
    history: Annotated[Optional[Path], typer.Option(
        envvar="CGDA_CONSOLE_HISTORY", help="history file (default ~/.cache/cgda/console_history)",
        show_default=False)] = None,
) -> None:
    """Word commands to a module, as `yarp rpc` sends them: a REPL, or a script from -c or stdin.

    Exit code of a script: 0 when every command succeeds, 1 at the first that fails (it stops
    there), 2 when nobody answers. `estop [REASON]` and `estop reset` engage and reset the
    emergency stop of every board under --prefix, whatever the target.
    """
    from modules.console.repl import Console, default_history, prompt_session, rpc_key
    from shared.bus import InvalidKey
    from shared.contracts.estop import EStopClient
    from shared.tool import client_node, client_settings

    try:
        key = rpc_key(target)
    except InvalidKey as exc:
        raise typer.BadParameter(str(exc), param_hint="TARGET") from None
    settings = client_settings(connect, namespace)
    with client_node("console", settings) as node:
        shell = Console(node.client(key, timeout=timeout),
                        estop=EStopClient(node, _key(prefix or settings.prefix, "--prefix"), tool="cgda console"))
        if command or not sys.stdin.isatty():
            try:
                outcome = shell.run_script(command or sys.stdin)
            except KeyboardInterrupt:
                raise typer.Exit(130) from None
            raise typer.Exit(outcome)
        shell.interact(prompt_session(history or default_history(), shell.completer))


def echo(
    key: Annotated[str, typer.Argument(help="key expression, e.g. teoSim/leftArm/state or 'tracker/**'")],
    count: Annotated[Optional[int], typer.Option("--count", "-n", min=1, help="exit after N samples",
                                                 show_default=False)] = None,
    json: Annotated[bool, typer.Option("--json", help="one JSON object per sample, arrays in full")] = False,
    connect: Connect = None,
    namespace: Namespace = None,
) -> None:
    """Print the samples on a key, decoded by their schema."""
    from modules.console.echo import echo as run_echo
    from shared.tool import client_node, client_settings

    key = _key(key, "KEY")
    with client_node("echo", client_settings(connect, namespace)) as node:
        try:
            run_echo(node.session, key, count, json)
        except KeyboardInterrupt:
            pass


def hz(
    key: Annotated[str, typer.Argument(help="key expression to measure")],
    window: Annotated[float, typer.Option(min=0.01, help="seconds of arrivals the statistics cover")] = 5.0,
    connect: Connect = None,
    namespace: Namespace = None,
) -> None:
    """Report the rate of samples on a key, with min/max/std of the intervals, once a second."""
    from modules.console.hz import hz as run_hz
    from shared.tool import client_node, client_settings

    key = _key(key, "KEY")
    with client_node("hz", client_settings(connect, namespace)) as node:
        try:
            run_hz(node.session, key, window)
        except KeyboardInterrupt:
            pass


def pub(
    key: Annotated[str, typer.Argument(help="key to publish on, e.g. teoSim/leftArm/command")],
    schema: Annotated[str, typer.Argument(help="message schema, e.g. cgda.JointCommand (or …/1)")],
    fields: Annotated[Optional[list[str]], typer.Argument(
        help="FIELD=VALUE… in YARP words: mode=posd values=\"(10 20 0 0 0 0)\"", show_default=False)] = None,
    rate: Annotated[float, typer.Option(min=0.001, help="messages per second")] = 10.0,
    once: Annotated[bool, typer.Option("--once", help="publish one message and exit")] = False,
    wait: Annotated[float, typer.Option(min=0.0, help="seconds to wait for a subscriber first")] = 2.0,
    connect: Connect = None,
    namespace: Namespace = None,
) -> None:
    """Publish a message built from the command line, checked against its schema."""
    from modules.console.pub import FieldError, build_message, publish
    from shared.tool import client_node, client_settings, fail

    key = _key(key, "KEY")
    given = fields or []
    try:
        msg = build_message(schema, given)
    except FieldError as exc:
        raise fail(str(exc), 2) from None    # 2: a usage error, as typer reports one
    stamp = "stamp" in msg.__struct_fields__ and not any(f.startswith("stamp=") for f in given)
    with client_node("pub", client_settings(connect, namespace)) as node:
        try:
            publish(node, key, msg, rate, once, wait, stamp)
        except KeyboardInterrupt:
            pass


def estop(
    reason: Annotated[Optional[str], typer.Option("--reason", help="why (shown in every board's status)",
                                                  show_default=False)] = None,
    reset: Annotated[bool, typer.Option("--reset", help="release the estop: the boards take commands again")] = False,
    prefix: Prefix = None,
    wait: Annotated[float, typer.Option(min=0.1, help="seconds to wait for the boards to answer")] = 2.0,
    connect: Connect = None,
    namespace: Namespace = None,
) -> None:
    """Engage the emergency stop of every control board (or --reset it): they hold and refuse commands until reset.

    Exit code: 0 when every board that answers obeys, 1 when one does not, 2 when no board
    answers (nothing latched the estop).
    """
    from shared.contracts.estop import EStopClient
    from shared.tool import Outcome, client_node, client_settings, fail

    settings = client_settings(connect, namespace)
    key_prefix = _key(prefix or settings.prefix, "--prefix")
    with client_node("estop", settings) as node:
        client = EStopClient(node, key_prefix)
        boards = client.reset(wait) if reset else client.engage(reason or "", wait)
    if not boards:
        raise fail(f"no control board answers under {key_prefix}/estop: nothing is stopped", Outcome.NO_ANSWER)
    wanted = not reset
    for part, state in sorted(boards.items()):
        print(f"{key_prefix}/{part}: estop {'engaged' if state.engaged else 'released'}"
              f"{f' ({state.reason}, by {state.source})' if state.engaged else ''}")
    if any(state.engaged != wanted for state in boards.values()):
        raise typer.Exit(Outcome.FAIL)


def register(app: typer.Typer) -> None:
    """Adds console, echo, hz, pub and estop to `app`: `python -m modules.console`'s commands."""
    for command in (console, echo, hz, pub, estop):
        app.command()(command)
