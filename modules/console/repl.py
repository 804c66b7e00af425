"""`cgda console TARGET`: `yarp rpc` for one module's word vocabulary, with completion from `help`.

Every module answers `help` with `[[usage, help], …]` (shared.bus.rpc.Vocabulary), so the console
needs no knowledge of any module: what it completes is what the target says it understands.
One word is the console's own, whatever the target: `estop [REASON]` / `estop reset` engages or
resets the emergency stop of every control board (shared/contracts/estop.py).
"""
from __future__ import annotations

import os
import re
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any, Iterable, Iterator, TextIO

from prompt_toolkit import PromptSession
from prompt_toolkit.auto_suggest import AutoSuggestFromHistory
from prompt_toolkit.completion import CompleteEvent, Completer, Completion
from prompt_toolkit.document import Document
from prompt_toolkit.history import FileHistory
from prompt_toolkit.input import Input
from prompt_toolkit.output import Output

from shared.bus import RpcClient, RpcError, WordsError, format_words, parse_words, validate_key
from shared.bus.messages import RpcReply
from shared.bus.rpc import DEFAULT_TIMEOUT
from shared.tool import Outcome

if TYPE_CHECKING:
    from shared.contracts.estop import EStopClient

_UNQUOTED_SEMICOLON = re.compile(r';(?=(?:[^"]*"[^"]*")*[^"]*$)')
_PLACEHOLDER_CHARS = set("()<>[]{}|=…")


def rpc_key(target: str) -> str:
    """`teoSim/leftArm` → `teoSim/leftArm/rpc`; a YARP-style leading '/' or a trailing '/rpc' is accepted."""
    key = target.strip("/")
    if key != "rpc" and not key.endswith("/rpc"):
        key += "/rpc"
    return validate_key(key, "console target")


def default_history() -> Path:
    """~/.cache/cgda/console_history (XDG_CACHE_HOME respected)."""
    cache = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(cache) / "cgda" / "console_history"


def split_commands(text: str) -> list[str]:
    """`set pos 0 10; get encs` → two commands; blanks dropped, a ';' inside quotes kept."""
    return [part.strip() for part in _UNQUOTED_SEMICOLON.split(text) if part.strip()]


def is_help_table(value: Any) -> bool:
    """`[[usage, text, declaration], …]` (`declaration` a map; older servers send two columns)."""
    return isinstance(value, list) and all(
        isinstance(row, list) and len(row) in (2, 3) and all(isinstance(c, str) for c in row[:2])
        and (len(row) == 2 or isinstance(row[2], dict)) for row in value)


def format_help(rows: list[list[Any]]) -> str:
    """The `help` reply as an aligned two-column list; a long-running command says how long it may take."""
    width = max((len(row[0]) for row in rows), default=0)
    return "\n".join(f"  {row[0]:<{width}}  {row[1]}{_long_running(row)}".rstrip() for row in rows)


def _long_running(row: list[Any]) -> str:
    timeout = row[2].get("timeout", DEFAULT_TIMEOUT) if len(row) == 3 else DEFAULT_TIMEOUT
    return f" (may take up to {timeout:g} s)" if timeout > DEFAULT_TIMEOUT else ""


def format_reply(reply: RpcReply) -> str:
    """`[ok] value` / `[fail] error`, values in YARP bottle syntax."""
    if not reply.ok:
        return f"[fail] {reply.error}"
    return "[ok]" if reply.value is None else f"[ok] {format_words(reply.value)}"


def _is_placeholder(word: str) -> bool:
    """Argument names in a usage (`j`, `v`, `(…)`, `pos|vel`) as opposed to command words (`set`, `pos`)."""
    return len(word) == 1 or bool(_PLACEHOLDER_CHARS.intersection(word))


class VocabularyCompleter(Completer):
    """Completes command words, one at a time, from the target's `help` rows.

    A usage's command words are its leading words up to the first argument placeholder (a
    one-letter word or one with brackets, `|`, `=`, `…`); a placeholder `a|b|c` offers its choices.
    """

    def __init__(self, rows: list[list[Any]] | None = None) -> None:
        self.rows: list[list[Any]] = rows or []

    def candidates(self, typed: list[str], current: str) -> dict[str, str]:
        """Next-word candidates {word: description} after the words `typed`, starting with `current`."""
        found: dict[str, str] = {}
        for usage, text, *_ in self.rows:
            words = usage.split()
            n = next((i for i, w in enumerate(words) if _is_placeholder(w)), len(words))
            command, args = words[:n], words[n:]
            if len(typed) < n and command[:len(typed)] == typed:
                options, done = [command[len(typed)]], len(typed) + 1 == n
            elif typed[:n] == command and len(typed) - n < len(args) and "|" in args[len(typed) - n]:
                options, done = args[len(typed) - n].split("|"), False
            else:
                continue
            meta = (f"{usage} — {text}" if text else usage) if done else ""
            for word in options:
                if word.startswith(current):
                    found.setdefault(word, meta)
        return found

    def get_completions(self, document: Document, complete_event: CompleteEvent) -> Iterator[Completion]:
        before = document.text_before_cursor
        typed = before.split()
        current = "" if not before or before[-1].isspace() else typed.pop()
        for word, meta in sorted(self.candidates(typed, current).items()):
            yield Completion(word, start_position=-len(current), display_meta=meta)


class Console:
    """Sends word commands to one RPC key and prints the replies the way `yarp rpc` does."""

    def __init__(self, client: RpcClient, out: TextIO = sys.stdout, err: TextIO = sys.stderr,
                 estop: EStopClient | None = None) -> None:
        self.client, self.out, self.err, self.estop = client, out, err, estop
        self.completer = VocabularyCompleter()

    @property
    def target(self) -> str:
        return self.client.key.removesuffix("/rpc")

    def refresh_help(self) -> bool:
        """Loads the completion table from the target's `help`; False when it does not answer."""
        try:
            reply = self.client.ask("help")
        except RpcError:
            return False
        if reply.ok and is_help_table(reply.value):
            self.completer.rows = reply.value
        return reply.ok

    def execute(self, text: str) -> Outcome:
        """One command line: parse, send, print the reply."""
        try:
            words = parse_words(text)
        except WordsError as exc:
            print(f"[fail] {exc}", file=self.out, flush=True)
            return Outcome.FAIL
        if words[:1] == ["estop"] and self.estop is not None:
            return self.emergency_stop(words[1:])
        try:
            reply = self.client.ask(*words)
        except RpcError as exc:
            print(f"[fail] {exc} (is the module running? `cgda ls` lists the live ones)", file=self.err, flush=True)
            return Outcome.NO_ANSWER
        if reply.ok and words == ["help"] and is_help_table(reply.value):
            self.completer.rows = reply.value
            print(format_help(reply.value), file=self.out, flush=True)
        else:
            print(format_reply(reply), file=self.out, flush=True)
        return Outcome.OK if reply.ok else Outcome.FAIL

    def emergency_stop(self, args: list[Any]) -> Outcome:
        """`estop [REASON]` engages, `estop reset` resets the estop of every board under the prefix."""
        assert self.estop is not None
        reset = args == ["reset"]
        boards = self.estop.reset() if reset else self.estop.engage(" ".join(map(str, args)))
        key = f"{self.estop.prefix}/estop"
        if not boards:
            print(f"[fail] no control board answers under {key}: nothing is stopped", file=self.out, flush=True)
            return Outcome.NO_ANSWER
        obeyed = sorted(part for part, state in boards.items() if state.engaged != reset)
        missed = sorted(set(boards) - set(obeyed))
        if missed:
            print(f"[fail] {key}: {', '.join(missed)} did not take it", file=self.out, flush=True)
            return Outcome.FAIL
        print(f"[ok] {key} {'reset' if reset else 'engaged'} on {', '.join(obeyed)}", file=self.out, flush=True)
        return Outcome.OK

    def run_script(self, lines: Iterable[str]) -> Outcome:
        """Runs commands in order (`;` separates several on a line, `#` starts a comment line);
        stops at the first that fails, as a script should before it moves an arm any further."""
        for line in lines:
            if line.lstrip().startswith("#"):
                continue
            for command in split_commands(line):
                outcome = self.execute(command)
                if outcome is not Outcome.OK:
                    return outcome
        return Outcome.OK

    def interact(self, session: PromptSession[str]) -> None:
        """The REPL: Ctrl-C clears the line (or stops waiting for a reply), Ctrl-D ends it."""
        if not self.refresh_help():
            print(f"(nobody answers on {self.client.key} yet; completion starts once it does)", file=self.err)
        print(f"{self.client.key}: 'help' lists the commands, Tab completes them, Ctrl-D exits", file=self.out)
        while True:
            try:
                for command in split_commands(session.prompt(f"{self.target}> ")):
                    self.execute(command)
            except KeyboardInterrupt:       # at the prompt, or while waiting for a reply
                continue
            except EOFError:
                return
            if not self.completer.rows:
                self.refresh_help()


def prompt_session(history: Path, completer: Completer, input: Input | None = None,
                   output: Output | None = None) -> PromptSession[str]:
    """A prompt with persistent history and Tab completion (input/output given for tests)."""
    history.parent.mkdir(parents=True, exist_ok=True)
    return PromptSession(history=FileHistory(str(history)), completer=completer,
                         auto_suggest=AutoSuggestFromHistory(), complete_while_typing=False,
                         input=input, output=output)
