"""`spawn: early`: a module spawned with the app, whose imports overlap the start of the modules it needs.

    python -m modules.supervisor.gate PACKAGE --name ID [the module's flags…]

imports what `modules/PACKAGE/__main__.py` imports (the slow part of a Python module's start: numpy,
scipy, cma, matplotlib, …), then waits until the supervisor declares the liveliness token
`@start/ID`, which it does once every module in the module's `needs` is ready, and then runs the
module as `python -m modules.PACKAGE` would, with the same flags. So the module itself needs no
code to wait for its needs. The bus comes from the CGDA_* variables every module is given, so a
module on another host waits the same way.
"""
from __future__ import annotations

import ast
import importlib
import importlib.util
import runpy
import sys
import threading
from dataclasses import replace
from pathlib import Path

import zenoh

from shared.bus import BusSettings, Node

GATE = "@start"


def gate_key(module_id: str) -> str:
    """The liveliness token the supervisor declares when `module_id` may start."""
    return f"{GATE}/{module_id}"


def preimport(package: str) -> None:
    """Imports the modules that `modules/<package>/__main__.py` imports at its top, without running it."""
    spec = importlib.util.find_spec(f"modules.{package}.__main__")
    if spec is None or spec.origin is None:
        raise SystemExit(f"gate: no module package modules/{package} with a __main__.py")
    for node in ast.parse(Path(spec.origin).read_text()).body:
        if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            importlib.import_module(node.module)
        elif isinstance(node, ast.Import):
            for alias in node.names:
                importlib.import_module(alias.name)


def wait_for_gate(module_id: str) -> None:
    opened = threading.Event()

    def on_token(sample: zenoh.Sample) -> None:
        if sample.kind == zenoh.SampleKind.PUT:
            opened.set()

    settings = replace(BusSettings.from_env(), mode="client", listen=())
    with Node(f"gate-{module_id}", settings, presence=False) as node:
        sub = node.session.liveliness().declare_subscriber(gate_key(module_id), on_token, history=True)
        try:
            opened.wait()
        finally:
            sub.undeclare()         # a callback subscriber left declared can hang the session's close


def main(argv: list[str] | None = None) -> int:
    package, *args = sys.argv[1:] if argv is None else argv
    module_id = args[args.index("--name") + 1]
    try:
        preimport(package)
        wait_for_gate(module_id)
    except KeyboardInterrupt:       # stopped before its needs were ready
        return 130
    sys.argv = [f"modules.{package}", *args]
    runpy.run_module(f"modules.{package}", run_name="__main__", alter_sys=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
