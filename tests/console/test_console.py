"""`cgda console` against a real module process over Zenoh: scripts and their exit codes, a target
nobody serves, an unreachable router, and the REPL driven key by key through prompt_toolkit."""
from __future__ import annotations

import io
import os
import pty
import select
import subprocess
import sys
import threading
from pathlib import Path

import pytest
from prompt_toolkit.input import create_pipe_input
from prompt_toolkit.output import DummyOutput

from modules.console.repl import Console, prompt_session
from shared.bus import free_endpoint
from tests.support import ROOT, Bus, wait_until

pytestmark = pytest.mark.timeout(60)

CONSOLE = ("-m", "modules.console", "console")


def run(bus: Bus, *argv: str, stdin: str = "", entry: tuple[str, ...] = CONSOLE) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, *entry, *argv], env=bus.env(), cwd=ROOT, input=stdin,
                          capture_output=True, text=True, timeout=30)


@pytest.fixture
def arm(bus: Bus) -> Bus:
    bus.spawn("tests/console/toy_arm.py", "--prefix", "toySim", name="toy_arm")
    return bus


def test_scripts_print_replies_and_exit_by_outcome(arm: Bus) -> None:
    r = run(arm, "toySim/toyArm", "-c", "set pos 1 15; get encs", "-c", "get llim 0")
    assert (r.returncode, r.stdout.splitlines()) == (0, ["[ok]", "[ok] (0 15 0 0 0 0)", "[ok] (-90 90)"]), r.stderr

    r = run(arm, "toySim/toyArm", "-c", "get encs; set pos 0 500; set pos 2 30")
    assert r.returncode == 1
    assert r.stdout.splitlines() == ["[ok] (0 15 0 0 0 0)", "[fail] [500.0] outside [-90, 90]"]

    r = run(arm, "toySim/toyArm", "-c", "set poss (1 2")         # never leaves the console
    assert r.returncode == 1 and "[fail] unbalanced '('" in r.stdout

    r = run(arm, "toySim/toyArm", stdin="# a script on stdin\nset poss (1 2 3 4 5 6)\nget enc 2\n")
    assert (r.returncode, r.stdout.splitlines()) == (0, ["[ok]", "[ok] 3"]), r.stderr

    r = run(arm, "console", "/toy_arm", "-c", "status", entry=("-c", "from modules.cli import main; main()"))
    assert r.returncode == 0 and r.stdout.startswith("[ok] ((name toy_arm) (prefix toySim)"), r.stderr

    r = run(arm, "toySim/toyArm", "-c", "help")                  # help is a table, not a bottle
    lines = r.stdout.splitlines()
    assert r.returncode == 0 and len(lines) == 10 and "[" not in r.stdout, r.stdout
    assert "  get encs                               encoder positions (deg)" in lines
    assert "  set icmd cmod j pos|vel|posd|torq|idl  control mode of one joint" in lines


def test_nobody_answering_or_a_bad_target_exits_2_saying_so(bus: Bus) -> None:
    r = run(bus, "teoSim/leftArm", "-c", "get encs", "--timeout", "0.3")
    assert r.returncode == 2 and r.stdout == ""
    assert "no module answers on teoSim/leftArm/rpc within 0.3 s" in r.stderr
    r = run(bus, "teo//leftArm", "-c", "get encs")
    assert r.returncode == 2 and "invalid console target" in r.stderr


def test_an_unreachable_router_exits_2_naming_the_endpoint(bus: Bus) -> None:
    endpoint = free_endpoint()
    r = run(bus, "teoSim/leftArm", "--connect", endpoint, "-c", "get encs")
    assert r.returncode == 2 and "cannot open a Zenoh session" in r.stderr and endpoint in r.stderr


def test_repl_completes_from_help_and_keeps_history(arm: Bus, tmp_path: Path) -> None:
    node = arm.node()
    out = io.StringIO()
    shell = Console(node.client("toySim/toyArm/rpc"), out, out)
    history = tmp_path / "history"

    def drive(steps: list[tuple[str, str | None]]) -> None:
        """Types each step's keys into a real prompt; waits until the line reads as expected."""
        with create_pipe_input() as keys:
            session = prompt_session(history, shell.completer, input=keys, output=DummyOutput())
            repl = threading.Thread(target=shell.interact, args=(session,))
            repl.start()
            try:
                for typed, expect in steps:
                    keys.send_text(typed)
                    if expect is not None:
                        assert wait_until(lambda: session.default_buffer.text == expect, 10), \
                            f"after {typed!r} the line reads {session.default_buffer.text!r}, not {expect!r}"
            finally:
                keys.send_text("\x03\x04")        # Ctrl-C clears the line, Ctrl-D ends the REPL
                repl.join(10)
            assert not repl.is_alive()

    drive([("get ll", None), ("\t", "get llim"), (" 0\r", None),
           ("set ic", None), ("\t", "set icmd"), (" c\t", "set icmd cmod"), (" 3 to\t", "set icmd cmod 3 torq"),
           ("\r", None), ("get icmd cmds\r", None), ("bogus words\r", None)])
    text = out.getvalue()
    assert "toySim/toyArm/rpc: 'help' lists the commands" in text
    assert "[ok] (-90 90)" in text and "[ok] (pos pos pos torq pos pos)" in text
    assert "[fail] unknown command 'bogus words'" in text

    drive([("\x1b[A", "bogus words"), ("\x1b[A", "get icmd cmds"), ("\r", None)])   # a new session's ↑ recalls
    assert out.getvalue().count("[ok] (pos pos pos torq pos pos)") == 2


def test_interactive_console_in_a_terminal(arm: Bus, tmp_path: Path) -> None:
    """The real `cgda console` on a pseudo-terminal: prompt, a command, Ctrl-D, history on disk."""
    primary, secondary = pty.openpty()
    history = tmp_path / "h" / "console_history"
    env = {**arm.env(), "CGDA_CONSOLE_HISTORY": str(history), "PROMPT_TOOLKIT_NO_CPR": "1", "TERM": "xterm"}
    proc = subprocess.Popen([sys.executable, *CONSOLE, "toySim/toyArm"], env=env, cwd=ROOT,
                            stdin=secondary, stdout=secondary, stderr=secondary)
    os.close(secondary)
    seen = b""

    def expect(text: bytes) -> None:
        """Reads the terminal until `text` appears after what was matched before."""
        nonlocal seen
        while text not in seen:
            ready, _, _ = select.select([primary], [], [], 15)
            assert ready, f"no {text!r} on the terminal; it shows {seen[-400:]!r}"
            seen += os.read(primary, 4096)
        seen = seen[seen.index(text) + len(text):]

    try:                    # keys go in only at a prompt: between prompts the terminal is not raw
        expect(b"toySim/toyArm>")
        os.write(primary, b"set pos 4 12.5\r")
        expect(b"[ok]\r\n")
        expect(b"toySim/toyArm>")
        os.write(primary, b"get encs\r")
        expect(b"[ok] (0 0 0 0 12.5 0)")
        expect(b"toySim/toyArm>")
        os.write(primary, b"\x04")
        with pytest.raises(OSError):      # the terminal closes when the console exits
            expect(b"never shown")        # (reading also keeps the console from blocking on output)
        assert proc.wait(timeout=10) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        os.close(primary)
    assert "+get encs" in history.read_text()
