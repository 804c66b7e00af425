"""The `cgda` command: the composition root, the one file that imports the modules' command lines.

Every command is a row of `COMMANDS`: its name, the help line `cgda --help` lists, and where its
typer command or group lives. A provider is imported only when its command is invoked (`--help`
included), so `cgda --help` imports none and `cgda ls` imports the supervisor's command line
alone: no scipy, dartpy, OpenCV or canopen before an argument is read.
"""
from __future__ import annotations

import importlib
from functools import cached_property
from typing import TYPE_CHECKING, Any

import typer
import typer.main
from typer.core import TyperCommand, TyperGroup

if TYPE_CHECKING:
    from typer._click import Command, Context

COMMANDS: tuple[tuple[str, str, str], ...] = (
    ("run", "Run an app: start its modules in dependency order, watch them, stop them cleanly on Ctrl-C.",
     "modules.supervisor.cli:run"),
    ("ls", "List live modules and the keys each publishes, subscribes to and serves.",
     "modules.supervisor.cli:ls"),
    ("agent", "Start, watch and stop modules on this host for a supervisor on another (`host:` in app files).",
     "modules.supervisor.agent:agent"),
    ("console", "Word commands to a module, as `yarp rpc` sends them: a REPL, or a script from -c or stdin.",
     "modules.console.cli:console"),
    ("echo", "Print the samples on a key, decoded by their schema.", "modules.console.cli:echo"),
    ("hz", "Report the rate of samples on a key, with min/max/std of the intervals, once a second.",
     "modules.console.cli:hz"),
    ("pub", "Publish a message built from the command line, checked against its schema.",
     "modules.console.cli:pub"),
    ("estop", "Engage the emergency stop of every control board (or --reset it): they hold and refuse commands "
              "until reset.", "modules.console.cli:estop"),
    ("select", "DMF: print demonstration and feature z-scores and what is kept.", "shared.cgda.cli:select_cmd"),
    ("learn", "DMF then generalization; saves the action in the library.", "shared.cgda.cli:learn_cmd"),
    ("recognize", "Rank the library's actions by cost against each query (cheapest first).",
     "shared.cgda.cli:recognize_cmd"),
    ("robot", "Robot descriptions: URDF generation and kinematics.", "shared.robot.cli:robot_app"),
    ("plan", "Drive the CGDA planner: execute, learn, job, cancel.", "modules.cgda_planner.cli:plan"),
    ("track", "Run the camera tracker on a video or image folder and print the features of every frame.",
     "modules.camera_tracker.cli:track"),
    ("thesis", "Reproduce chapter 7: run every experiment's app and write one report beside the thesis's results.",
     "modules.thesis.cli:thesis"),
    ("schema", "Message schemas: their fields, types and units.", "shared.contracts.cli:schema"),
)
"""(name, help line, "package.module:attr" of a typer command function or a typer.Typer group)."""


class LazyCommand(TyperCommand):
    """Stands for a provider's command in the listing; the provider is imported when it is invoked."""

    def __init__(self, name: str, help: str, target: str) -> None:
        super().__init__(name, help=help)
        self.target = target

    @cached_property
    def command(self) -> Command:
        """The provider's own click command (or group), built as typer builds it."""
        module, _, attr = self.target.partition(":")
        provider = getattr(importlib.import_module(module), attr)
        if isinstance(provider, typer.Typer):
            return typer.main.get_group(provider)
        single = typer.Typer(add_completion=False)
        single.command(self.name)(provider)
        return typer.main.get_command(single)

    def make_context(self, info_name: str | None, args: list[str], parent: Context | None = None,
                     **extra: Any) -> Context:
        """Parses with the real command, so the context (and what it invokes) is the provider's."""
        return self.command.make_context(info_name, args, parent, **extra)


class LazyGroup(TyperGroup):
    """The `cgda` group, made of `COMMANDS`' placeholders."""

    def __init__(self, **attrs: Any) -> None:
        super().__init__(**attrs)
        for name, help, target in COMMANDS:
            self.add_command(LazyCommand(name, help, target))


app = typer.Typer(cls=LazyGroup, no_args_is_help=True, add_completion=False)


@app.callback()
def cgda() -> None:
    """Continuous Goal-Directed Actions over Eclipse Zenoh."""


def main() -> None:
    app()


if __name__ == "__main__":
    main()
