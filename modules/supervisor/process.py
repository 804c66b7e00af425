"""One supervised child process: its own process group, its output teed to the console and a log
file, and a stop that escalates SIGINT → SIGTERM → SIGKILL over the whole process tree.

Each child runs in a new session so that a Ctrl-C at the terminal reaches the supervisor only,
which then stops the modules in reverse dependency order instead of all at once.
"""
from __future__ import annotations

import ctypes
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Callable, TextIO

import psutil

_PR_SET_CHILD_SUBREAPER = 36


def become_subreaper() -> None:
    """Makes orphaned grandchildren (daemonized helpers of a module) our children, so that the final
    sweep finds and ends them instead of leaving them to init. Linux only; elsewhere a no-op."""
    if sys.platform.startswith("linux"):
        ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_CHILD_SUBREAPER, 1, 0, 0, 0)


def end_processes(procs: list[psutil.Process], timeout: float) -> list[psutil.Process]:
    """SIGINT, then SIGTERM, then SIGKILL, each followed by up to `timeout` s; returns survivors."""
    alive = procs
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
        _send(alive, sig)
        _, alive = psutil.wait_procs(alive, timeout=timeout)
        if not alive:
            break
    return alive


def _send(procs: list[psutil.Process], sig: int) -> None:
    for p in procs:
        try:
            p.send_signal(sig)
        except (psutil.NoSuchProcess, psutil.AccessDenied):
            pass


class Console:
    """Multiplexes lines from many processes onto one stream, each prefixed `[label] `."""

    def __init__(self, out: TextIO) -> None:
        self._out, self._lock = out, threading.Lock()

    def line(self, label: str, text: str) -> None:
        with self._lock:
            self._out.write(f"[{label}] {text}\n")
            self._out.flush()


class ManagedProcess:
    """A started child. `on_exit(self)` is called from a watcher thread when it ends."""

    def __init__(self, label: str, argv: list[str], env: dict[str, str], log_file: Path,
                 console: Console, on_exit: Callable[["ManagedProcess"], None]) -> None:
        self.label, self.argv = label, argv
        self.started = time.monotonic()
        self.exited = threading.Event()
        self.returncode: int | None = None
        log_file.parent.mkdir(parents=True, exist_ok=True)
        self._log = log_file.open("a", encoding="utf-8")
        self._log_lock = threading.Lock()
        self._log_users = 2              # the output pump and the exit watcher; the last one closes
        try:
            self._proc = subprocess.Popen(argv, env=env, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                                          stderr=subprocess.STDOUT, start_new_session=True)
        except OSError as exc:
            self._log.close()
            raise OSError(f"{label}: cannot start {argv[0]!r}: {exc.strerror}") from exc
        self.pid = self._proc.pid
        self._write(f"# {time.strftime('%Y-%m-%d %H:%M:%S')} started pid {self.pid}: {' '.join(argv)}")
        self._pump = threading.Thread(target=self._copy_output, args=(console,), name=f"log:{label}", daemon=True)
        self._pump.start()
        threading.Thread(target=self._watch, args=(on_exit,), name=f"wait:{label}", daemon=True).start()

    def _write(self, text: str) -> None:
        with self._log_lock:
            if not self._log.closed:
                self._log.write(text + "\n")
                self._log.flush()

    def _release_log(self) -> None:
        with self._log_lock:
            self._log_users -= 1
            if self._log_users == 0:
                self._log.close()

    def _copy_output(self, console: Console) -> None:
        assert self._proc.stdout is not None
        for raw in self._proc.stdout:    # ends when the child and every helper holding the pipe are gone
            text = raw.decode("utf-8", "replace").rstrip("\r\n")
            self._write(text)
            console.line(self.label, text)
        self._release_log()

    def _watch(self, on_exit: Callable[["ManagedProcess"], None]) -> None:
        self.returncode = self._proc.wait()
        self._pump.join(timeout=1.0)     # the last lines before the exit go out first
        self._write(f"# {time.strftime('%Y-%m-%d %H:%M:%S')} exited with code {self.returncode}")
        self._release_log()
        self.exited.set()
        on_exit(self)

    @property
    def running(self) -> bool:
        return not self.exited.is_set()

    def uptime(self) -> float:
        return time.monotonic() - self.started

    def descendants(self) -> list[psutil.Process]:
        try:
            return psutil.Process(self.pid).children(recursive=True)
        except psutil.NoSuchProcess:
            return []

    def stop(self, timeout: float) -> int | None:
        """Ends the child and everything it started: SIGINT, SIGTERM, SIGKILL, `timeout` s each.

        Signals go to the child's process group and to each descendant (helpers may have left the
        group); Linux never reuses a pid that is still some group's id, so killpg is safe after exit.
        """
        tree = self.descendants()
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
            tree = [p for p in tree if p.is_running()] + [p for p in self.descendants() if p not in tree]
            try:
                os.killpg(self.pid, sig)
            except ProcessLookupError:
                pass
            _send(tree, sig)
            deadline = time.monotonic() + timeout
            self.exited.wait(timeout)
            _, tree = psutil.wait_procs(tree, timeout=max(0.0, deadline - time.monotonic()))
            if not self.running and not tree:
                break
        return self.returncode
