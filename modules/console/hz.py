"""`cgda hz KEY`: how often samples arrive on a key, as `ros2 topic hz` reports it."""
from __future__ import annotations

import sys
import threading
import time
from collections import deque
from typing import NamedTuple, TextIO

import numpy as np
import zenoh


class RateStats(NamedTuple):
    rate: float       # Hz, 1 / mean interval
    min: float        # s
    max: float        # s
    std: float        # s
    samples: int      # arrivals in the window


class RateMeter:
    """Arrival times over a sliding window of `window` seconds → rate and interval statistics."""

    def __init__(self, window: float) -> None:
        if not window > 0:
            raise ValueError(f"window must be a positive number of seconds, not {window}")
        self.window = window
        self.total = 0
        self._times: deque[float] = deque()

    def add(self, t: float) -> None:
        self.total += 1
        self._times.append(t)
        while self._times[0] < t - self.window:
            self._times.popleft()

    def stats(self, now: float) -> RateStats | None:
        """Statistics of the arrivals within `window` of `now`; None with fewer than two."""
        times = [t for t in self._times if t >= now - self.window]
        if len(times) < 2:
            return None
        gaps = np.diff(times)
        return RateStats(float(1.0 / gaps.mean()), float(gaps.min()), float(gaps.max()), float(gaps.std()),
                         len(times))


def format_stats(s: RateStats) -> str:
    return (f"average rate: {s.rate:.3f}\n"
            f"\tmin: {s.min:.3f}s max: {s.max:.3f}s std dev: {s.std:.5f}s window: {s.samples}")


def hz(session: zenoh.Session, key: str, window: float, out: TextIO = sys.stdout,
       report_every: float = 1.0) -> None:
    """Reports once a second until Ctrl-C. Arrivals are stamped on Zenoh's thread, the only work
    done there, so the reports do not delay the measurement."""
    meter, lock = RateMeter(window), threading.Lock()

    def arrived(_: zenoh.Sample) -> None:
        now = time.monotonic()
        with lock:
            meter.add(now)

    session.declare_subscriber(key, arrived)
    seen = 0
    while True:
        time.sleep(report_every)
        with lock:
            fresh, seen = meter.total > seen, meter.total
            stats = meter.stats(time.monotonic())
        if not fresh:
            print("no new messages", file=out, flush=True)
        elif stats:
            print(format_stats(stats), file=out, flush=True)
