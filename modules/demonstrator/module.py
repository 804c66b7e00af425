"""The scripted demonstrator: moves the scene's objects through the simulator's RPC as a person
would, and brackets each repetition with `start` / `stop` on the recorder.

Per repetition: the objects are put at their start and held still for `--settle` s (so the
camera sees them before recording), the recorder starts a demonstration of the action (its folder
is named after it), the poses stream at 50 Hz, the recorder stops. With `--paced-by` a tracker's
features key, the script's clock waits while that camera's frames do not come (a loaded machine
stalls the render or the tracker): the object pauses instead of jumping, so the recording holds the
whole motion. Several `--action`s are shown one after another, `--count` repetitions each, and what
one action does not use is put away out of the camera's view (`shared.scripted.AWAY`), so one
tracker sees each action's object alone (thesis 7.2). After the last repetition the module ends;
its exit status says whether all went well.
"""
from __future__ import annotations

import argparse
import time
from typing import Any, Iterator

import numpy as np

from shared.bus import RpcError, validate_chunk, validate_key
from shared.contracts import keys
from shared.contracts.sim import SimClient
from shared.contracts.tracker import Features
from shared.module import Module
from shared.scripted import ACTIONS, AWAY, RATE, Demonstration, demonstrations

LAG = 0.05    # s of motion the script may run ahead of the newest frame of --paced-by
STALL = 10.0  # s without a frame of --paced-by: the camera is gone, not slow


class Demonstrator(Module):
    """Scripted demonstrations of CLEAN, MOVE, PAINT, ROTATE and the block task in the simulator."""
    name = "demonstrator"
    period = 1.0 / RATE

    @classmethod
    def add_arguments(cls, parser: argparse.ArgumentParser) -> None:
        parser.add_argument("--action", choices=ACTIONS, nargs="+", required=True,
                            help="the action(s) to demonstrate, one after another")
        parser.add_argument("--count", type=int, default=5, help="repetitions to record of each action")
        parser.add_argument("--bad", type=int, default=0, help="the last N repetitions of each action are done wrong")
        parser.add_argument("--duration", type=float, default=5.0, help="mean duration of a repetition (s)")
        parser.add_argument("--settle", type=float, default=0.5, help="still time before recording (s)")
        parser.add_argument("--seed", type=int, default=0)
        parser.add_argument("--recorder", default="recorder", help="the recorder module's name")
        parser.add_argument("--sim", default=None, help="simulator RPC key (default <prefix>/sim/rpc)")
        parser.add_argument("--paced-by", default=None, metavar="KEY",
                            help="a tracker's features key: the motion waits while its frames do not come")

    def configure(self, args: argparse.Namespace) -> None:
        if not 0 <= args.bad <= args.count or args.count < 1:
            raise ValueError(f"--count {args.count} must be ≥ 1 and --bad {args.bad} within 0..count")
        self.sim = SimClient(self.node, args.sim or keys.sim_rpc(self.prefix))
        self.recorder = self.node.client(keys.module_rpc(validate_chunk(args.recorder, "recorder name")), timeout=5.0)
        rng = np.random.default_rng(args.seed)
        self.demos = [d for action in args.action
                      for d in demonstrations(action, args.count, rng, bad=args.bad, duration=args.duration)]
        self.objects = {obj for d in self.demos for obj in d.paths}
        self.recorded: list[dict[str, Any]] = []
        self._clock = self._seen_at = 0.0     # script time (s) of the repetition shown, and at its newest frame
        self._seen_wall = time.monotonic()      # when that frame came
        self._frames = (self.node.subscriber(validate_key(args.paced_by), Features, on_message=self._seen)
                        if args.paced_by else None)
        self.sim.scene()                    # both must answer before anything moves
        self.recorder.call("status")
        self._script = self._run()

    def _run(self) -> Iterator[None]:
        """One step per update: a generator keeps the script readable and the module responsive."""
        for i, demo in enumerate(self.demos):
            for obj in sorted(self.objects - demo.paths.keys()):
                self.sim.set_pose(obj, AWAY)
            self._pose(demo, 0)
            yield from self._wait(self.args.settle)
            folder = self.recorder.call("start", demo.action)
            yield from self._show(demo)
            reply = self.recorder.call("stop")
            self.recorded.append({"action": demo.action, "folder": folder, "bad": demo.bad,
                                  "samples": reply["samples"]})
            self.log.info("%s, repetition %d/%d%s: %s", demo.action, i + 1, len(self.demos),
                          " (done wrong)" if demo.bad else "", reply)

    def _show(self, demo: Demonstration) -> Iterator[None]:
        """The poses at the script's clock: wall time, held back to `LAG` past the newest paced frame."""
        self._clock = self._seen_at = 0.0
        last = self._seen_wall = time.monotonic()
        shown = 0
        while self._clock < demo.t[-1] + 1 / RATE:
            now = time.monotonic()
            self._clock += now - last
            last = now
            if self._frames is not None:
                if now - self._seen_wall > STALL:
                    raise TimeoutError(f"no frame on {self.args.paced_by} for {STALL:.0f} s")
                self._clock = min(self._clock, self._seen_at + LAG)
            k = int(np.searchsorted(demo.t, self._clock, side="right")) - 1
            if k > shown:
                self._pose(demo, k)
                shown = k
            yield

    def _seen(self, _: Features) -> None:
        self._seen_at, self._seen_wall = self._clock, time.monotonic()

    def _wait(self, seconds: float) -> Iterator[None]:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            yield

    def _pose(self, demo: Demonstration, k: int) -> None:
        for obj, path in demo.paths.items():
            turn = demo.rpy[obj][k] if obj in demo.rpy else ()
            self.sim.set_pose(obj, path[k], turn)

    def update(self) -> None:
        try:
            next(self._script)
        except StopIteration:
            self.log.info("recorded %d demonstration(s) of %s", len(self.recorded), ", ".join(self.args.action))
            self.stop()
        except (RpcError, TimeoutError) as exc:
            self.log.error("demonstration aborted: %s", exc)
            self.exit_code = 1
            self.stop()

    def status(self) -> dict[str, Any]:
        return {"action": self.args.action, "recorded": self.recorded}
