"""Fixtures for supervisor tests: a fresh loopback port and namespace per test, app files written on
the fly, real supervisor processes (ended at teardown) and a client session on their router."""
from __future__ import annotations

import subprocess
import sys
import threading
import uuid
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterator

import pytest

from shared.bus import BusSettings, Node, free_endpoint
from tests.support import interrupt

ROOT = Path(__file__).resolve().parents[2]
COUNTER = Path(__file__).resolve().parent / "counter.py"



@dataclass(frozen=True)
class Bus:
    endpoint: str
    namespace: str

    def header(self, name: str = "t") -> str:
        return f"name: {name}\nzenoh: {{listen: '{self.endpoint}', namespace: {self.namespace}}}\n"

    def client(self) -> Node:
        return Node("tclient", BusSettings(mode="client", connect=(self.endpoint,), listen=(),
                                           namespace=self.namespace, connect_timeout=3.0), presence=False)


@pytest.fixture
def bus() -> Bus:
    return Bus(free_endpoint(), f"t{uuid.uuid4().hex[:10]}")


def _counter(name: str, *flags: str) -> str:
    return "[" + ", ".join(["python", str(COUNTER), "--name", name, "--period", "0.05", *flags]) + "]"


@pytest.fixture
def counter() -> Callable[..., str]:
    """counter(name, *flags): a YAML flow list running the test counter module as `name`."""
    return _counter


class SupervisorProcess:
    """`python -m modules.supervisor APP` with its output collected line by line."""

    def __init__(self, app: Path, run_dir: Path, *flags: str) -> None:
        self.run_dir = run_dir
        self.proc = subprocess.Popen([sys.executable, "-m", "modules.supervisor", str(app), "--run-dir", str(run_dir),
                                      *flags], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        self.lines: list[str] = []
        self.closed = False
        self._new = threading.Condition()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            with self._new:
                self.lines.append(line.rstrip("\n"))
                self._new.notify_all()
        with self._new:
            self.closed = True
            self._new.notify_all()

    @property
    def output(self) -> str:
        return "\n".join(self.lines)

    def wait_for(self, text: str, timeout: float = 10.0) -> int:
        """Index of the first output line containing `text`; fails with the whole output otherwise."""
        def found() -> int | None:
            return next((i for i, line in enumerate(self.lines) if text in line), None)
        with self._new:
            if not self._new.wait_for(lambda: found() is not None or self.closed, timeout):
                pytest.fail(f"no line with {text!r} within {timeout} s:\n{self.output}")
            index = found()
        if index is None:
            pytest.fail(f"supervisor exited ({self.proc.returncode}) without {text!r}:\n{self.output}")
        return index

    def index(self, text: str) -> int:
        return next(i for i, line in enumerate(self.lines) if text in line)

    def wait_exit(self, timeout: float = 15.0) -> int:
        """The exit code, once all output has been read."""
        with self._new:
            if not self._new.wait_for(lambda: self.closed, timeout):
                pytest.fail(f"supervisor still running after {timeout} s:\n{self.output}")
        return self.proc.wait(timeout)

    def end(self) -> None:
        interrupt(self.proc, 15)


@pytest.fixture
def supervise(tmp_path: Path, bus: Bus) -> Iterator[Callable[[str | Path], SupervisorProcess]]:
    """supervise(modules_yaml) writes an app on this test's bus and starts a supervisor on it;
    supervise(path) runs an existing app file moved onto this test's bus by --listen/--namespace."""
    started: list[SupervisorProcess] = []

    def start(app: str | Path) -> SupervisorProcess:
        run_dir = tmp_path / f"run{len(started)}"
        if isinstance(app, Path):
            started.append(SupervisorProcess(app, run_dir, "--listen", bus.endpoint, "--namespace", bus.namespace))
        else:
            path = tmp_path / f"app{len(started)}.yaml"
            path.write_text(bus.header() + app)
            started.append(SupervisorProcess(path, run_dir))
        return started[-1]

    yield start
    for run in started:
        run.end()
