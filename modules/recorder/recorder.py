"""The recorder module (YARP's datadumper): any set of keys into one folder per demonstration.

`<dir>/<action>/<NNN>/<key>/data.log` (+ `info.log`), NNN counting each action's demonstrations
from 001. One run owns its `--dir`: a recorder refuses to start on a folder holding an earlier
run's demonstrations unless `--append` (then numbering goes on), so two runs never mix silently
under one glob. Controlled over `recorder/rpc` — `start [action]`, `stop`, `next` — so from the
console or a script; `start` records the action it is given (a demonstrator showing several),
`--action` when none.
Samples are written from Zenoh's callback as they arrive (nothing is queued to be lost); a
sample that cannot be recorded is counted, logged once per burst and dropped. A demonstration is
marked complete only when `stop`/`next` ends it; one still recording when the recorder is told to
quit (Ctrl-C, the app ending) is closed at a sample boundary but marked interrupted, since the
movement it holds was cut short; one cut by SIGKILL has no end marker. Readers skip both.
"""
from __future__ import annotations

import argparse
import re
import shutil
import threading
from pathlib import Path
from typing import Any

import zenoh

from shared.bus import RpcError, validate_chunk, validate_key
from shared.bus.codec import DecodeError, Header
from shared.bus.node import BurstLog
from shared.module import Module

from .dump import StreamWriter, flatten

_DEMO = re.compile(r"^\d{3,}$")


class Recorder(Module):
    """Records keys into YARP datadumper files, one folder per demonstration."""
    name = "recorder"
    period = 0.1

    @classmethod
    def add_arguments(cls, parser: argparse.ArgumentParser) -> None:
        parser.add_argument("--key", action="append", required=True,
                            help="key expression to record (repeatable; wildcards record each key matched)")
        parser.add_argument("--dir", type=Path, default=Path("demos"), help="root folder of the recordings")
        parser.add_argument("--action", default="action",
                            help="action name: the folder under --dir (when 'start' names none)")
        parser.add_argument("--start", action="store_true",
                            help="start the first demonstration at once (it still ends with 'stop' or 'next': "
                                 "one the recorder quits in is marked interrupted)")
        parser.add_argument("--append", action="store_true",
                            help="record into a --dir holding earlier runs' demonstrations, numbering on")

    def configure(self, args: argparse.Namespace) -> None:
        self.keys = [validate_key(k) for k in args.key]
        self.action = validate_chunk(args.action, "action name")
        earlier = _demonstrations(args.dir)
        if earlier and not args.append:
            raise ValueError(f"{args.dir} holds {len(earlier)} demonstration(s) of an earlier run "
                             f"({', '.join(earlier[:3])}{', …' if len(earlier) > 3 else ''}): record into "
                             f"another --dir, move them away, or pass --append to number on after them")
        if earlier:
            self.log.info("appending to %s after its %d demonstration(s)", args.dir, len(earlier))
        self.lock = threading.Lock()
        self.demo: Path | None = None
        self.writers: dict[str, StreamWriter] = {}
        self.rejected = 0
        self.done: list[str] = []
        self._warn = BurstLog(self.log)
        self.vocabulary.add("start", self._start_demo, args="[action]",
                            help="begin the next demonstration (of action, default --action); replies its folder")
        self.vocabulary.add("stop", self._stop_demo, help="end the demonstration; replies samples per key")
        self.vocabulary.add("next", self._next_demo, args="[action]",
                            help="stop, then start the next demonstration (of action)")
        # raw samples: any schema the recorder can flatten
        self._subs = [self.node.raw_subscriber(key, self._on_sample) for key in self.keys]
        if args.start:
            self._start_demo()

    def _on_sample(self, sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        with self.lock:
            if self.demo is None:
                return
            try:
                row = flatten(key, str(sample.encoding), sample.payload.to_bytes())
                header = Header.unpack(sample.attachment.to_bytes() if sample.attachment else None)
                writer = self.writers.get(key)
                if writer is None:
                    writer = self.writers[key] = StreamWriter(self.demo.joinpath(*key.split("/")), key, row)
                writer.write(header.seq if header else -1, row)
            except DecodeError as exc:
                self.rejected += 1
                self._warn(f"not recorded: {exc} [{self.rejected} so far]")

    # -- RPC -----------------------------------------------------------------------------------
    def _start_demo(self, action: str | None = None) -> str:
        root = self.args.dir / (self.action if action is None else validate_chunk(action, "action name"))
        with self.lock:
            if self.demo is not None:
                raise RpcError(f"already recording {self.demo}; 'stop' or 'next' first")
            root.mkdir(parents=True, exist_ok=True)
            used = [int(p.name) for p in root.iterdir() if p.is_dir() and _DEMO.match(p.name)]
            self.demo = root / f"{max(used, default=0) + 1:03d}"
            self.demo.mkdir()
            self.log.info("recording %s", self.demo)
            return str(self.demo)

    def _stop_demo(self) -> dict[str, Any]:
        return self._end_demo(ended=True)

    def _end_demo(self, ended: bool) -> dict[str, Any]:
        """Closes the demonstration's files, marked complete if it `ended`, else interrupted."""
        with self.lock:
            if self.demo is None:
                raise RpcError("not recording; 'start' first")
            counts = {k: w.samples for k, w in self.writers.items()}
            for w in self.writers.values():
                w.close(ended)
            demo, self.demo, self.writers = self.demo, None, {}
        if not counts:                       # nothing arrived: leave no empty demonstration behind
            shutil.rmtree(demo)
        elif ended:
            self.done.append(str(demo))
        else:
            self.log.warning("stopped mid-demonstration: %s marked interrupted (readers skip it)", demo)
        self.log.info("stopped %s: %s", demo, counts or "no samples")
        return {"folder": str(demo), "samples": counts}

    def _next_demo(self, action: str | None = None) -> str:
        if action is not None:
            validate_chunk(action, "action name")      # before the running demonstration stops
        self._stop_demo()
        return self._start_demo(action)

    def status(self) -> dict[str, Any]:
        with self.lock:
            return {"recording": str(self.demo) if self.demo else None, "keys": self.keys,
                    "samples": {k: w.samples for k, w in self.writers.items()},
                    "rejected": self.rejected, "demonstrations": list(self.done)}

    def close(self) -> None:
        if self.demo is not None:
            self._end_demo(ended=False)


def _demonstrations(root: Path) -> list[str]:
    """The demonstration folders `<action>/<NNN>` under `root`, as `action/NNN`."""
    if not root.is_dir():
        return []
    return sorted(f"{d.parent.name}/{d.name}" for a in root.iterdir() if a.is_dir()
                  for d in a.iterdir() if d.is_dir() and _DEMO.match(d.name))
