"""Runs one experiment's app as a user would (`cgda run`), sized by parameter overrides.

The app file is copied into the experiment's folder with the overrides applied (so the folder holds
exactly what ran), started on a fresh loopback port in its own process group, and ended by its id
when it outlives its time limit. Paths in app files are relative to the project's root, so the app
runs there; everything it writes is redirected into the experiment's folder by the overrides.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from shared.bus import free_endpoint
from shared.launch import Overrides, apply_overrides, write_document
from shared.yamlfile import YamlFileError, read_yaml

ROOT = Path(__file__).resolve().parents[2]


class ExperimentError(RuntimeError):
    """An experiment's app could not be prepared (unknown module id, unreadable app file)."""


@dataclass(frozen=True)
class AppRun:
    """What one app run left: its exit status, wall time and where its files are."""
    app: Path
    folder: Path
    returncode: int
    seconds: float

    @property
    def log(self) -> Path:
        return self.folder / "run.log"

    def tail(self, lines: int = 15) -> str:
        text = self.log.read_text(errors="replace").splitlines() if self.log.exists() else []
        return "\n".join(text[-lines:])


def sized_app(app: Path, overrides: Overrides, out: Path) -> Path:
    """Writes `app` with `overrides` applied (the rule of `cgda run APP MODULE.PARAM=VALUE`) to `out`."""
    try:
        tree = read_yaml(ROOT / app)
        if not isinstance(tree, dict):
            raise YamlFileError(f"{app}: not an app file (a mapping: name, modules, ...)")
        apply_overrides(tree, overrides, str(app))
    except YamlFileError as e:
        raise ExperimentError(str(e)) from None
    return write_document(tree, out)


def run_app(app: Path, overrides: Overrides, folder: Path, timeout: float) -> AppRun:
    """Runs `app` sized by `overrides` with its run folder in `folder`; never outlives `timeout`."""
    folder.mkdir(parents=True, exist_ok=True)
    copy = sized_app(app, overrides, folder / "app.yaml")
    argv = [sys.executable, "-m", "modules.cli", "run", str(copy), "--run-dir", str(folder / "run"),
            "--listen", free_endpoint()]
    start = time.monotonic()
    with (folder / "run.log").open("wb") as log:
        proc = subprocess.Popen(argv, cwd=ROOT, stdout=log, stderr=subprocess.STDOUT,
                                env={**os.environ, "PYTHONPATH": str(ROOT)}, start_new_session=True)
        try:
            code = proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGINT)          # the supervisor stops its modules on SIGINT
            try:
                proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
            code = -1
        finally:
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
    return AppRun(app, folder, code, time.monotonic() - start)
