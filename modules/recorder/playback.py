"""The player (YARP's dataplayer): a recorded demonstration back onto keys with its original timing.

Reads the recorder's layout (`<demo>/<key>/data.log` + `info.log`) or the lab's, as in the
icra2018 logs (`<action>/<stream>/data-N.log`, no info file: pass `--number N`). Each stream is
timed on its own clock from its first sample (the lab's streams disagree by minutes), scaled by
`--speed`, optionally looped. Messages keep their recorded stamps, so a replay recorded again
gives the same files. Files are parsed by `shared.cgda.data` (the reader `cgda learn` uses), so a
last line cut short by a crash is dropped with a warning and bad lines are named the same way.
"""
from __future__ import annotations

import argparse
import heapq
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from shared.bus import join
from shared.contracts.board import JointState
from shared.contracts.tracker import Features
from shared.cgda.data import DataError, DataWarning, YarpLog, read_yarp_log
from shared.module import Module


@dataclass(frozen=True)
class Stream:
    """One key's recording, and what its messages were (from the info.log, else the folder's name)."""
    key: str
    schema: str
    object: str
    log: YarpLog

    @property
    def t(self) -> np.ndarray:
        return self.log.t

    @property
    def values(self) -> np.ndarray:
        return self.log.values

    def message(self, i: int) -> Features | JointState:
        names = [f.name for f in self.log.features]
        if self.schema == "cgda.JointState/1":
            return JointState(names=names, position=self.values[i], stamp=float(self.t[i]))
        return Features(object=self.object, names=names, values=self.values[i],
                            units=[f.unit for f in self.log.features], stamp=float(self.t[i]))


def read_stream(data: Path, stream: str) -> Stream:
    """A data file and the info.log beside it (if any); `stream` is its folder relative to the demo.
    An incomplete recording is replayed as it is, with a `DataWarning` saying so."""
    log = read_yarp_log(data)
    if not log.recording.complete:
        warnings.warn(f"{data}: incomplete recording ({log.recording}: not closed at the end of its demonstration); "
                      f"replayed as recorded", DataWarning, stacklevel=2)
    return Stream(log.info.get("key") or stream, log.info.get("schema", "cgda.Features/1"),
                  log.info.get("object") or stream.rsplit("/", 1)[-1], log)


def read_demonstration(folder: Path, number: int | None = None) -> list[Stream]:
    """Every stream of one demonstration: `*/data.log` under `folder`, or `*/data-N.log` with `number`."""
    name = "data.log" if number is None else f"data-{number}.log"
    files = sorted(folder.rglob(name))
    if not files:
        hint = "" if number is not None else " (lab logs are data-N.log: give the demonstration number)"
        raise DataError(f"{folder}: no {name} files{hint}")
    streams = []
    for f in files:
        stream = f.parent.relative_to(folder).as_posix()
        if stream == ".":
            stream = folder.name
        streams.append(read_stream(f, stream))
    return streams


class Schedule:
    """When each sample is due, in seconds from the start of playback, all streams merged in order."""

    def __init__(self, streams: list[Stream], speed: float) -> None:
        if not speed > 0:
            raise ValueError(f"speed must be > 0, got {speed}")
        self.streams, self.speed = streams, speed
        self.duration = max((s.t[-1] - s.t[0]) for s in streams) / speed
        self.rewind()

    def rewind(self) -> None:
        self._heap = [(0.0, k, 0) for k in range(len(self.streams))]
        heapq.heapify(self._heap)

    def due(self, elapsed: float) -> list[tuple[int, int]]:
        """(stream, row) pairs due by `elapsed` s, in time order, each returned once."""
        out = []
        while self._heap and self._heap[0][0] <= elapsed:
            _, k, i = heapq.heappop(self._heap)
            out.append((k, i))
            s = self.streams[k]
            if i + 1 < len(s.t):
                heapq.heappush(self._heap, ((s.t[i + 1] - s.t[0]) / self.speed, k, i + 1))
        return out

    @property
    def finished(self) -> bool:
        return not self._heap


class Player(Module):
    """Replays a recorded demonstration onto its keys (dataplayer)."""
    name = "player"
    period = 0.002

    @classmethod
    def add_arguments(cls, parser: argparse.ArgumentParser) -> None:
        parser.add_argument("folder", type=Path, help="a demonstration folder, or a lab action folder with --number")
        parser.add_argument("--number", type=int, default=None, help="demonstration N of lab logs (data-N.log)")
        parser.add_argument("--speed", type=float, default=1.0, help="time factor: 2 plays twice as fast")
        parser.add_argument("--loop", action="store_true", help="start over at the end")
        parser.add_argument("--key-prefix", default="", help="prepended to every key")
        parser.add_argument("--paused", action="store_true", help="wait for 'play' over RPC")
        parser.add_argument("--exit-at-end", action="store_true", help="end the module when playback ends")
        parser.add_argument("--wait", type=float, default=2.0,
                            help="seconds to wait for a subscriber on every key before playing starts")

    def configure(self, args: argparse.Namespace) -> None:
        self.streams = read_demonstration(args.folder, args.number)
        self.schedule = Schedule(self.streams, args.speed)
        self.pubs = []
        for s in self.streams:
            cls = JointState if s.schema == "cgda.JointState/1" else Features
            self.pubs.append(self.node.publisher(join(args.key_prefix, s.key), cls, latched=False, lossless=True))
        self.sent = [0] * len(self.streams)
        self.loops = 0
        self.playing = not args.paused
        self._subscribers_by = time.monotonic() + args.wait   # a recorder that just started must not miss the start
        self._t0 = time.monotonic()
        self._elapsed = 0.0
        self.vocabulary.add("play", self._play, help="start or resume playback")
        self.vocabulary.add("pause", self._pause, help="hold playback where it is")
        self.vocabulary.add("rewind", self._rewind, help="back to the first sample")
        self.log.info("%d stream(s), %.2f s at speed %g: %s", len(self.streams), self.schedule.duration,
                      args.speed, ", ".join(p.key for p in self.pubs))

    def update(self) -> None:
        if not self.playing:
            return
        if self._subscribers_by is not None:
            if not all(p.matching for p in self.pubs) and time.monotonic() < self._subscribers_by:
                return
            self._subscribers_by, self._t0 = None, time.monotonic()
        self._elapsed = time.monotonic() - self._t0
        for k, i in self.schedule.due(self._elapsed):
            self.pubs[k].put(self.streams[k].message(i))
            self.sent[k] += 1
        if self.schedule.finished:
            self.loops += 1
            if self.args.loop:
                self._rewind()
            elif self.args.exit_at_end:
                self.stop()
            else:
                self.playing = False

    def _play(self) -> str:
        if self.schedule.finished:
            self._rewind()
        self._t0 = time.monotonic() - self._elapsed
        self.playing = True
        return "playing"

    def _pause(self) -> str:
        self.playing = False
        return "paused"

    def _rewind(self) -> str:
        self.schedule.rewind()
        self._elapsed, self._t0 = 0.0, time.monotonic()
        return "rewound"

    def status(self) -> dict[str, Any]:
        return {"playing": self.playing, "elapsed": self._elapsed, "duration": self.schedule.duration,
                "subscribed": {p.key: p.matching for p in self.pubs},
                "loops": self.loops, "sent": {p.key: n for p, n in zip(self.pubs, self.sent)},
                "finished": self.schedule.finished}
