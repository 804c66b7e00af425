"""`cgda --help` and every command's --help import no heavy dependency: providers load lazily."""
from __future__ import annotations

import inspect
import subprocess
import sys
from pathlib import Path

import pytest

from modules.cli import COMMANDS, LazyCommand

ROOT = Path(__file__).resolve().parents[1]
HEAVY = {"scipy", "dartpy", "cv2", "matplotlib", "canopen"}


def imported(*args: str) -> set[str]:
    """Top-level packages that `python -m modules.cli ARGS` imports, read from -X importtime."""
    run = subprocess.run([sys.executable, "-X", "importtime", "-m", "modules.cli", *args],
                         cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, run.stderr
    assert "Usage:" in run.stdout
    return {line.rsplit("|", 1)[1].strip().split(".")[0]
            for line in run.stderr.splitlines() if line.startswith("import time:")}


def test_top_level_help_imports_no_provider() -> None:
    loaded = imported("--help")
    assert not loaded & (HEAVY | {"numpy", "zenoh", "shared"})


@pytest.mark.parametrize("command", [name for name, _, _ in COMMANDS])
def test_command_help_imports_nothing_heavy(command: str) -> None:
    assert not imported(command, "--help") & HEAVY


def test_ls_help_opens_no_session() -> None:
    assert not imported("ls", "--help") & {"numpy", "zenoh"}


@pytest.mark.parametrize("name,help,target", COMMANDS)
def test_listed_help_is_the_commands_own(name: str, help: str, target: str) -> None:
    """The table's help line is the first paragraph of the provider's help, so they cannot drift."""
    real = LazyCommand(name, help, target).command
    assert inspect.cleandoc(real.help or "").split("\n\n")[0].replace("\n", " ") == help
