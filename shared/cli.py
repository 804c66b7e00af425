"""The `cgda` command: one typer app; each area of the project registers its own commands.

Each provider module exposes `register(app: typer.Typer) -> None` and keeps its heavy imports
inside the command functions, so `cgda --help` stays fast.
"""
from __future__ import annotations

import importlib

import typer

PROVIDERS = (
    "modules.supervisor.cli",   # run, ls
    "modules.console.cli",      # console, echo, hz, pub
    "shared.cgda.cli",          # select, learn, recognize
    "shared.robot.cli",         # robot urdf / robot fk
    "modules.cgda_planner.cli", # plan execute / learn / actions / job / cancel
    "modules.camera_tracker.cli",  # track
)

app = typer.Typer(no_args_is_help=True, add_completion=False,
                  help="Continuous Goal-Directed Actions over Eclipse Zenoh.")
for _name in PROVIDERS:
    importlib.import_module(_name).register(app)


def main() -> None:
    app()
