"""`cgda run APP.yaml` (the supervisor) and `cgda ls` (what is live on a running system)."""
from __future__ import annotations

import json
import os
import time
from dataclasses import replace
from pathlib import Path
from typing import Optional

import typer


def run(
    app_file: Optional[Path] = typer.Argument(None, help="the app file (YAML)", show_default=False),
    launch_args: Optional[list[str]] = typer.Argument(
        None, metavar="[MODULE.PARAM=VALUE]...", show_default=False, help=(
            "set a module parameter for this run, VALUE read as YAML (3, [0, 1], true; empty: remove): "
            "a key of the module's parameters is replaced, else an entry PARAM=... of its `set:` list "
            "(the planner's execute options: planner.seed=3 planner.epsilon=6), else --PARAM VALUE is added")),
    run_dir: Optional[Path] = typer.Option(None, "--run-dir", help="run folder; default runs/<app>-<timestamp> "
                                                                  "(a sweep's: runs/<app>-sweep-<timestamp>)"),
    listen: Optional[str] = typer.Option(None, help="router endpoint, overriding zenoh.listen"),
    namespace: Optional[str] = typer.Option(None, help="Zenoh namespace, overriding zenoh.namespace"),
    repeat: Optional[int] = typer.Option(None, "--repeat", min=1, show_default=False,
                                         help="a sweep: run the app N times (per seed with --seeds), one after "
                                              "another, and write sweep.md and sweep.json"),
    seeds: Optional[str] = typer.Option(None, "--seeds", metavar="A..B|A,B,...", show_default=False,
                                        help="a sweep: one run per seed (A..B inclusive), given as MAIN.seed=S "
                                             "to the app's main module"),
    check: bool = typer.Option(False, "--check", help="validate the app file and exit"),
    schema: bool = typer.Option(False, "--schema", help="print the app file's JSON schema and exit"),
) -> None:
    """Run an app: start its modules in dependency order, watch them, stop them cleanly on Ctrl-C."""
    from modules.supervisor.app import AppError, check_app, read_app
    from modules.supervisor.app import schema as app_schema
    from shared.launch import parse_overrides, write_document

    if schema:
        typer.echo(json.dumps(app_schema(), indent=2))
        return
    if app_file is None:
        raise typer.BadParameter("give an app file, e.g. apps/demo_bus.yaml", param_hint="APP_FILE")
    args, sweeping = launch_args or [], repeat is not None or seeds is not None
    try:
        overrides = parse_overrides(args, AppError)
        tree = read_app(app_file, overrides, source="command line")
        app = check_app(tree, app_file)
        zenoh = {k: v for k, v in (("listen", listen), ("namespace", namespace)) if v is not None}
        if zenoh:   # re-validated like the file, so a bad --listen is reported the same way
            app = app.model_validate({**app.model_dump(), "zenoh": {**app.zenoh.model_dump(), **zenoh}})
            tree.setdefault("zenoh", {}).update(zenoh)
        if sweeping:
            from modules.supervisor.sweep import Sweep
            sweep = Sweep.plan(app_file, app, args, repeat or 1, seeds)
    except AppError as exc:
        typer.echo(str(exc), err=True)
        raise typer.Exit(2) from None
    except ValueError as exc:   # pydantic's error for an override given on the command line
        typer.echo(f"command line: {exc}", err=True)
        raise typer.Exit(2) from None
    if check:
        runs = f"; a sweep of {len(sweep.runs)} runs" if sweeping else ""
        typer.echo(f"{app_file}: app {app.name} is valid ({len(app.modules)} modules){runs}")
        return
    stamp = time.strftime('%Y%m%d-%H%M%S')
    if sweeping:
        flags = [word for k, v in zenoh.items() for word in (f"--{k}", v)]
        raise typer.Exit(sweep.run(run_dir or Path("runs") / f"{app.name}-sweep-{stamp}", flags))
    from modules.supervisor.supervisor import Supervisor

    folder = run_dir or Path("runs") / f"{app.name}-{stamp}"
    write_document(tree, folder / "app.yaml")
    raise typer.Exit(Supervisor(app, folder).run())


def ls(
    connect: Optional[str] = typer.Option(
        None, help="endpoint of the running system (env CGDA_CONNECT; default tcp/127.0.0.1:7447)",
        show_default=False),
    namespace: Optional[str] = typer.Option(None, help="Zenoh namespace of the app (env CGDA_NAMESPACE)",
                                            show_default=False),
    config: Optional[Path] = typer.Option(None, help="Zenoh config file: TLS, user/password, ACL "
                                                     "(env CGDA_ZENOH_CONFIG)", show_default=False),
    as_json: bool = typer.Option(False, "--json", help="print JSON instead of a table"),
    timeout: float = typer.Option(2.0, help="seconds to wait for the connection and the answers"),
) -> None:
    """List live modules and the keys each publishes, subscribes to and serves."""
    from shared.bus import BusSettings, Node

    settings = replace(BusSettings.from_flags(connect=connect, namespace=namespace, config=config),
                       mode="client", listen=(), connect_timeout=timeout)
    try:
        with Node(f"ls-{os.getpid()}", settings, presence=False) as node:
            found = node.live_modules(timeout=timeout)
    except ConnectionError:
        where = ",".join(settings.connect) + (f" (namespace {settings.namespace})" if settings.namespace else "")
        typer.echo(f"nothing answers on {where} within {timeout:g} s: is `cgda run` running there?", err=True)
        raise typer.Exit(1) from None
    if as_json:
        typer.echo(json.dumps(found, indent=2, sort_keys=True))
        return
    from rich.console import Console
    from rich.table import Table

    table = Table("module", "pid", "host", "kind", "key", box=None)
    for name, info in sorted(found.items()):
        rows = [(kind, key) for kind in ("pub", "sub", "rpc") for key in info.get("keys", {}).get(kind, [])]
        first = (name, str(info.get("pid", "?")), str(info.get("host", "?")))
        for i, (kind, key) in enumerate(rows or [("", "")]):
            table.add_row(*(first if i == 0 else ("", "", "")), kind, key)
    Console().print(table if found else "no live modules")
