"""One part's control board, as TEO's controlBoard_nws_yarp over its drivers: modes, limits,
watchdog, the 100 Hz state stream, whole timed trajectories and the joint RPC vocabulary.

Keys: `<prefix>/<part>/state` (JointState every update), `<prefix>/<part>/command` (streamed
JointCommand), `<prefix>/<part>/rpc` (TEO's joint vocabulary, `help` lists it),
`<prefix>/<part>/trajectory` (a JointTrajectory, answered by a TrajectoryResult when it ends).

Limits policy, on every path (RPC, stream, Cartesian motions, controllers' torques), with one
check (`Backend.check_limits`) before a value reaches the board's state: a non-finite value, a
position target outside the soft limits, a velocity above the joint's max velocity, a torque
above its max torque, or a reference speed or acceleration that is not positive or beyond its
bound (`backends/base.py`: ACCELERATION_BOUND) is **refused** ([fail] over RPC naming joint and
value, counted in `rejected` on the stream), never clamped. Streamed `posd` setpoints are
additionally rate-limited to the max velocity, so a jump in the stream becomes a bounded-speed
move. The back end re-checks every value, so nothing out of range reaches hardware. A
controller's torque that fails the check makes its joints hold position (posd), counted and
logged; the state stream goes on every period whatever a reference or the hardware did.

Faults (the back end's `faults()`: a drive fault, a lost heartbeat, lost hardware): the board
latches them. The faulted joints get the back end's quick stop and every joint of the part holds
where it is (their coordinated motion is lost); a running trajectory stops, the stream's queue
is dropped, and every command to the part is refused naming joint and reason, so nothing sent
during the fault runs later. The fault is logged once when it happens and once when the hardware
reports no fault any more; the joint stays faulted until `set icmd cmod J fidl` (the back end
recovers there; refused while it still reports the fault), after which it is idle, and `pos`
or `posd` hold where it is. `get encs` (and the other readings) fail naming the reason while the
back end says a reading is stale (`JointReading.stale`: the simulator's state stopped coming).

Emergency stop (`shared/contracts/estop.py`): an engaged estop on `<prefix>/estop` makes every
board hold (or quick-stop, then hold: `estop_reaction`), stops its trajectory, and refuses every
commanding word, the stream and trajectories until it is reset; `stop`/`stos` and the read
words keep working and `status` shows who engaged it and why. Each board answers
`<prefix>/estop/<part>` with the state it obeys and adopts the newest of the others' at start,
so a board (re)started while the estop is engaged comes up engaged; with an `estop_file` it also
keeps the state there (written atomically on every change), so a controller manager restarted
while no other board is up comes up engaged too.

Watchdog: when joints driven by the command stream get no command for `watchdog` seconds
(100 ms), they hold position: `posd` joints freeze their setpoint, `vel`/`torq` joints switch
to `posd` at the measured position. RPC commands are one-shot and not watched.

Trajectories: the whole path is checked before anything moves (`trajectory.py`: finite, inside
the position limits, no segment beyond a joint's max velocity; a refusal names point and joint),
then this board's own loop samples it every period and sends the positions as `posd` does, so no
client stream is needed and the watchdog is not involved: the trajectory is its joints' command
source. Its joints must be in `pos` or `posd`; they run in `posd` meanwhile and get their mode
back at the end, holding the last point (`pos` joints: as their `pos` target). `set stop`/`set
stos`, a mode change or any command to one of its joints (RPC, stream, Cartesian) stops it where
it is; the answer says `stopped` with the last point reached. While the arm cannot follow (the
hardware's reading is stale, a joint is faulted, or a joint lags its reference by more than
`lead`: a simulator slower than real time) the trajectory's clock stands still and the joints
hold, so the arm follows the path instead of cutting corners to catch up; after `grace` it stops. The part's state carries its progress. One trajectory at a time:
requests are served in turn, and one that waited more than 2 s behind another is refused unrun
(its client may have given up).
"""
from __future__ import annotations

import logging
import os
import threading
import time
from abc import ABC, abstractmethod
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import msgspec
import numpy as np

from modules.controller_manager.backends.base import (ACCELERATION_BOUND, Backend, BackendError, JointReading,
                                                      LimitError, Setting)
from modules.controller_manager.trajectory import Plan, Refused
from shared.bus import Node, RpcError, Vocabulary, join
from shared.bus.rpc import DEFAULT_TIMEOUT
from shared.contracts import estop, keys
from shared.contracts.board import (FORCE_IDLE, JointCommand, JointState, JointTrajectory, Mode, TrajectoryProgress,
                                    TrajectoryResult, TrajectoryStatus)
from shared.files import write_atomic

log = logging.getLogger(__name__)

ESTOP_REACTIONS = ("hold", "quick-stop")
"""What a board does when the estop engages: hold where it is, or the back end's quick stop first."""


class Controller(ABC):
    """A controller loaded on top of a part (gravity or friction compensation, …)."""

    name: str = "controller"

    @abstractmethod
    def torques(self, reading: JointReading) -> np.ndarray:
        """Feed-forward joint torques (N·m), added to the references of joints in `torq` mode."""


@dataclass(eq=False)
class _Run:
    """The trajectory being executed: its plan, its start, the modes its joints get back, its end."""
    request: JointTrajectory
    plan: Plan
    modes: list[Mode]
    t0: float                   # monotonic start, moved on by the time its clock stood still
    started: float              # wall clock of the start
    last: float                 # monotonic time of the last period
    stamp: float = 0.0          # the hardware reading's stamp, and when (monotonic) it last changed:
    fresh: float = 0.0          # staleness measured on this host's clock, whatever the hardware's
    waiting_since: float | None = None   # when its clock last began to stand still
    point: int = -1
    ended: threading.Event = field(default_factory=threading.Event)
    result: TrajectoryResult | None = None

    def progress(self, now: float) -> TrajectoryProgress:
        return TrajectoryProgress(id=self.request.id, point=self.point, points=len(self.plan.times),
                                  joints=self.plan.joints, elapsed=now - self.t0, started=self.started)


class ControlBoard:
    """Modes, limits, watchdog, trajectories and streams of one part over one back end."""

    def __init__(self, node: Node, prefix: str, part: str, backend: Backend, watchdog: float = 0.1,
                 done_tolerance: float = 0.2, settle: float = 1.0, grace: float = 2.0, stale: float = 0.05,
                 lead: float = 3.0, estop_reaction: str = "hold", estop_file: Path | None = None) -> None:
        """`done_tolerance` (deg): a move has arrived; `settle` (s): how long after its last point a
        trajectory waits for the joints to arrive before it answers completed all the same. A
        trajectory's clock stands still while the hardware's reading is older than `stale` (s),
        one of its joints is faulted, or its reference leads a joint by more than `lead` (deg: a
        simulator running slower than real time; TEO's servo lags ~2 deg at 40 deg/s), so the arm
        follows the path instead of cutting corners to catch up; after `grace` (s) it stops.
        `estop_reaction`: one of ESTOP_REACTIONS; `estop_file`: where the estop state is kept
        across restarts (none: only the other boards keep it)."""
        if estop_reaction not in ESTOP_REACTIONS:
            raise ValueError(f"estop reaction is one of {', '.join(ESTOP_REACTIONS)}, not {estop_reaction!r}")
        self.node, self.part, self.backend = node, part, backend
        self.joints = backend.joints
        self.dof = backend.dof
        self.names = [j.name for j in self.joints]
        self.prefix, self.base_key = prefix, join(prefix, part)   # base_key names the board in messages
        self.watchdog, self.done_tolerance, self.settle = watchdog, done_tolerance, settle
        self.grace, self.stale, self.lead = grace, stale, lead
        self.controllers: list[Controller] = []
        self.estop_reaction, self.estop_file = estop_reaction, estop_file
        self.estop = estop.RELEASED     # the estop state this board obeys (the newest announcement)
        self.faults: dict[int, str] = {}       # latched until `fidl`
        self._reported: set[int] = set()       # latched joints the back end still reports faulted
        self.rejected = 0              # stream commands refused
        self.watchdog_trips = 0
        self._lock = threading.RLock()
        self._stream_joints: set[int] = set()
        self._last_stream = 0.0
        self._inbox: deque[tuple[float, JointCommand]] = deque(maxlen=64)
        self._last_update = time.monotonic()
        self._warned: dict[str, float] = {}
        self._run: _Run | None = None
        self.vocabulary = Vocabulary(status=self.status)

    # -- life --------------------------------------------------------------------------------
    def open(self) -> None:
        self.backend.open()
        reading = self.backend.read()
        self.modes = list(reading.modes)
        self.pos_target = reading.position.copy()
        self.posd_target = reading.position.copy()
        self.posd_setpoint = reading.position.copy()
        self.torque_ref = np.zeros(self.dof)
        self.reading = reading
        self._state = self.node.publisher(keys.part_state(self.prefix, self.part), JointState)
        self._commands = self.node.subscriber(keys.part_command(self.prefix, self.part), JointCommand,
                                              depth=16, on_message=self._on_command, latched=False)
        self._fill_vocabulary()
        self.node.subscriber(keys.estop(self.prefix), estop.EStop, on_message=self._on_estop, latched=False)
        kept = estop.states(self.node, self.prefix)        # the latch the other boards keep, and this host's file
        if self.estop_file is not None:
            kept[str(self.estop_file)] = self._read_estop_file()
        self._on_estop(estop.newest(kept))
        self.node.serve_typed(keys.estop_state(self.prefix, self.part), estop.EStopQuery, lambda _: self.estop)
        self.node.serve(keys.part_rpc(self.prefix, self.part), self.vocabulary)
        # a trajectory queued behind another for longer than an ordinary command's timeout is not started late
        self.node.serve_typed(keys.part_trajectory(self.prefix, self.part), JointTrajectory, self.execute,
                              timeout=DEFAULT_TIMEOUT)

    def close(self) -> None:
        with self._lock:
            if self._run is not None:
                self._end(TrajectoryStatus.STOPPED, f"{self.base_key}: the board closed")
            self.backend.close()

    def add_controller(self, controller: Controller) -> None:
        with self._lock:
            self.controllers.append(controller)

    # -- the periodic step ---------------------------------------------------------------------
    def update(self) -> None:
        """One control period: back-end step, faults, watchdog, posd rate limit, torques, state.
        The state goes out every period, whatever a reference or the hardware did."""
        with self._lock:
            now = time.monotonic()
            dt, self._last_update = min(now - self._last_update, 0.05), now
            try:
                self._apply_stream()
                self.backend.update()
                self.reading = reading = self.backend.read()
                self._latch(reading.faults)
                if self._stream_joints and now - self._last_stream > self.watchdog:
                    self._trip_watchdog(reading)
                if self._run is not None:
                    self._advance(now, reading)
                posd = [j for j in range(self.dof) if self.modes[j] == Mode.POSD and j not in self.faults]
                if posd:
                    vmax = self.backend.max_velocity[posd] * dt
                    step = np.clip(self.posd_target[posd] - self.posd_setpoint[posd], -vmax, vmax)
                    if np.any(step != 0):
                        self.posd_setpoint[posd] += step
                        self.backend.write(Mode.POSD, self.posd_setpoint[posd], posd)
                torq = [j for j in range(self.dof) if self.modes[j] == Mode.TORQ and j not in self.faults]
                if torq:
                    self._torques(reading, torq)
            except BackendError as exc:
                self._warn("update", f"{self.base_key}: {exc}")
                if self._run is not None:
                    self._end(TrajectoryStatus.STOPPED, f"{self.base_key}: {exc}")
            reading = self.reading
            self._state.put(JointState(names=self.names, position=reading.position,
                                       velocity=reading.velocity, torque=reading.torque,
                                       mode=[m.value for m in self.modes], stamp=reading.stamp,
                                       trajectory=None if self._run is None else self._run.progress(now)))

    def _torques(self, reading: JointReading, torq: list[int]) -> None:
        """References plus the controllers' torques, checked like any reference: a controller
        whose torque fails the check leaves its joints holding position (posd)."""
        total = self.torque_ref.copy()
        for controller in self.controllers:
            total += np.asarray(controller.torques(reading), float)
        try:
            self.backend.check_limits(Mode.TORQ, total[torq], torq)
        except LimitError as exc:
            self.rejected += 1
            log.error("%s: refused a controller's torque (%s: %s); joints %s hold position",
                      self.base_key, ", ".join(c.name for c in self.controllers), exc, torq)
            for j in torq:
                self._set_mode(j, Mode.POSD)
            return
        self.backend.write(Mode.TORQ, total[torq], torq)

    # -- faults and the emergency stop ----------------------------------------------------------
    def _latch(self, reported: dict[int, str]) -> None:
        """Latches new faults and reacts once; logs once when the back end stops reporting them."""
        new = {j: why for j, why in reported.items() if j not in self.faults}
        if new:
            self.faults.update(new)
            joints = sorted(new)
            log.error("%s: joints %s faulted (%s); the part holds and refuses commands until "
                      "'set icmd cmod J fidl'", self.base_key, joints, new[joints[0]])
            self._halt(joints, f"joint {joints[0]} ({self.names[joints[0]]}) faulted: {new[joints[0]]}")
        gone = sorted(self._reported - set(reported))
        if gone:
            log.warning("%s: the hardware reports no fault on joints %s any more; they stay faulted until "
                        "'set icmd cmod J fidl'", self.base_key, gone)
        self._reported = set(reported) & set(self.faults)

    def _halt(self, quick: list[int], why: str) -> None:
        """The safe reaction: quick stop on `quick`, the trajectory stopped, the stream's queue
        dropped, and every joint of the part holding where it is."""
        try:
            if quick:
                self.backend.quick_stop(quick)
        except BackendError as exc:
            log.error("%s: quick stop of joints %s failed: %s", self.base_key, quick, exc)
        self._inbox.clear()
        if self._run is not None:
            self._end(TrajectoryStatus.STOPPED, f"{self.base_key}: {why}")
        self._hold(list(range(self.dof)), quick_stopped=set(quick))

    def _on_estop(self, state: estop.EStop) -> None:
        """Obeys an engagement at once, and a reset only when it is newer than the engagement (the
        boards' echoes of one are older or equal): a clock that runs behind must never make a board
        ignore an emergency stop."""
        with self._lock:
            if state.stamp <= self.estop.stamp and not (state.engaged and not self.estop.engaged):
                return
            was, self.estop = self.estop.engaged, state
            self._write_estop_file(state)
            if state.engaged:
                log.error("%s: EMERGENCY STOP engaged by %s: %s", self.base_key, state.source, state.reason)
                self._halt(list(range(self.dof)) if self.estop_reaction == "quick-stop" else [],
                           f"emergency stop: {state.reason} ({state.source})")
            elif was:
                log.warning("%s: emergency stop reset by %s; commands are accepted again", self.base_key,
                            state.source)

    def _read_estop_file(self) -> estop.EStop:
        """The state kept in `estop_file`; an unreadable file counts as engaged (reset to release)."""
        try:
            return msgspec.json.decode(self.estop_file.read_bytes(), type=estop.EStop)
        except FileNotFoundError:
            return estop.RELEASED
        except (OSError, msgspec.DecodeError) as exc:
            log.error("%s: estop file %s unreadable (%s): taken as engaged", self.base_key, self.estop_file, exc)
            return estop.EStop(engaged=True, reason=f"estop file unreadable: {exc}", source=str(self.estop_file),
                               stamp=time.time())

    def _write_estop_file(self, state: estop.EStop) -> None:
        if self.estop_file is None:
            return
        try:
            os.makedirs(self.estop_file.parent, exist_ok=True)
            write_atomic(self.estop_file, msgspec.json.encode(state))
        except OSError as exc:
            log.error("%s: cannot keep the estop state in %s: %s", self.base_key, self.estop_file, exc)

    def check_commandable(self) -> None:
        """Raises RpcError, with the reason, when the part takes no motion now (estop, a fault)."""
        with self._lock:
            self._refuse(range(self.dof))

    def _refuse(self, joints: Sequence[int], what: str = "commands") -> None:
        """Raises RpcError while the estop is engaged or a joint of the part is faulted."""
        if self.estop.engaged:
            raise RpcError(f"{self.base_key}: emergency stop engaged by {self.estop.source}: {self.estop.reason}; "
                           f"{what} are refused until it is reset ('cgda estop --reset')")
        self._latch(self.backend.faults())
        if self.faults:
            j = next((j for j in joints if j in self.faults), min(self.faults))
            raise RpcError(f"{self.base_key}: joint {j} ({self.names[j]}) is faulted: {self.faults[j]}; "
                           f"the part holds until 'set icmd cmod {j} fidl'")

    def _trip_watchdog(self, reading: JointReading) -> None:
        joints = sorted(self._stream_joints)
        self._stream_joints.clear()
        for j in joints:
            if self.modes[j] == Mode.POSD:
                self.posd_target[j] = self.posd_setpoint[j]
            elif self.modes[j] in (Mode.VEL, Mode.TORQ):
                self._set_mode(j, Mode.POSD)
        self.watchdog_trips += 1            # counted once the joints hold, so a reader of both sees them agree
        log.warning("%s: command stream silent for > %g s; joints %s hold position",
                    self.base_key, self.watchdog, joints)

    # -- trajectories ---------------------------------------------------------------------------
    def execute(self, request: JointTrajectory) -> TrajectoryResult:
        """Serves `<prefix>/<part>/trajectory`: checks and starts `request`, answers when it ends."""
        with self._lock:
            try:
                run = self._start(request)
            except (RpcError, BackendError) as exc:      # the hardware may be what refuses (lost, faulted)
                try:
                    here = self.backend.read().position
                except BackendError:
                    here = np.zeros(0)                   # no reading to give: none rather than a stale one
                return TrajectoryResult(status=TrajectoryStatus.REFUSED, reason=str(exc), id=request.id,
                                        position=here)
        while not run.ended.wait(0.5):
            with self._lock:              # a manager whose loop stopped must not hold the request forever
                if self._run is run and time.monotonic() - run.last > 2.0:
                    self._end(TrajectoryStatus.STOPPED, f"{self.base_key}: the control loop stopped running it")
        return run.result

    def _start(self, request: JointTrajectory) -> _Run:
        """Checks everything, then takes the joints (nothing moves before every check passed)."""
        where = f"{self.base_key}/trajectory"
        try:
            request.validate(where, self.dof)
        except ValueError as exc:
            raise RpcError(str(exc)) from None
        idx = self._joints(request.joints)
        self._refuse(idx, "trajectories")
        for j in idx:
            if self.modes[j] not in (Mode.POS, Mode.POSD):
                raise RpcError(f"{where}: joint {j} ({self.names[j]}) is in {self.modes[j].value} mode; "
                               f"trajectories run joints in pos or posd ('set icmd cmod {j} posd')")
        here = self.backend.read().position
        try:
            plan = Plan(request, idx, here[idx], [self.names[j] for j in idx], self.backend.lower[idx],
                        self.backend.upper[idx], self.backend.max_velocity[idx], jump=self.done_tolerance)
        except Refused as exc:
            raise RpcError(f"{where}: {exc}; nothing moved") from None
        if self._run is not None:         # the bus serves one request at a time; a caller in this process may not
            self._end(TrajectoryStatus.STOPPED, f"{self.base_key}: replaced by trajectory {request.id!r}")
        modes = [self.modes[j] for j in idx]
        switched: list[int] = []
        try:
            for j in idx:
                if self.modes[j] == Mode.POS:
                    self._set_mode(j, Mode.POSD)          # holding the measured position
                    switched.append(j)
                else:
                    self.posd_target[j] = self.posd_setpoint[j] = here[j]
                    self._stream_joints.discard(j)        # the trajectory is its command source now
        except BackendError as exc:
            for j in switched:                            # refused: the joints as they were
                try:
                    self._set_mode(j, Mode.POS)
                except BackendError:
                    pass                                  # the hardware refuses this too; its fault shows in status
            raise RpcError(f"{where}: {exc}") from None
        now = time.monotonic()
        self._run = _Run(request, plan, modes, t0=now, started=time.time(), last=now, fresh=now)
        return self._run

    def _advance(self, now: float, reading: JointReading) -> None:
        """One period of the running trajectory: its positions become the joints' posd targets.
        Its clock stands still (see __init__) while the arm cannot follow; after `grace` it stops."""
        run = self._run
        period, run.last = now - run.last, now
        if reading.stamp != run.stamp:
            run.stamp, run.fresh = reading.stamp, now
        joints = run.plan.joints
        lag = np.abs(self.posd_setpoint[joints] - reading.position[joints])
        if bad := [j for j in joints if j in self.faults]:
            why = f"joint {bad[0]} ({self.names[bad[0]]}) faulted: {self.faults[bad[0]]}"
        elif now - run.fresh > self.stale:
            why = f"no new hardware reading for {now - run.fresh:.2f} s"
        elif not lag.max() <= self.lead:             # NaN in a reading counts as lagging
            j = joints[int(np.argmax(lag))]
            why = f"joint {j} ({self.names[j]}) lags its reference by {lag.max():.1f} deg (blocked?)"
        else:
            why = ""
        if why:                               # the clock stands still; the joints hold their references
            run.t0 += period
            run.waiting_since = run.waiting_since or now
            if now - run.waiting_since > self.grace:
                self._end(TrajectoryStatus.STOPPED, f"{self.base_key}: {why} for more than {self.grace:g} s")
            return
        run.waiting_since = None
        elapsed = now - run.t0
        q, run.point = run.plan.sample(elapsed)
        self.posd_target[run.plan.joints] = q
        if elapsed >= run.plan.duration:
            off = np.abs(reading.position[run.plan.joints] - run.plan.last).max()
            if off <= self.done_tolerance or elapsed >= run.plan.duration + self.settle:
                self._end(TrajectoryStatus.COMPLETED)

    def _end(self, status: TrajectoryStatus, reason: str = "") -> None:
        """Ends the running trajectory: its joints get their modes back and hold (the last point
        when completed, where they are otherwise); then its request is answered."""
        run, self._run = self._run, None
        problems = []
        for j, mode, last in zip(run.plan.joints, run.modes, run.plan.last):
            try:
                if mode == Mode.POS:
                    self._set_mode(j, Mode.POS)           # holding the measured position, then
                    if status == TrajectoryStatus.COMPLETED:
                        self.backend.write(Mode.POS, [last], [j])
                        self.pos_target[j] = last
                elif status != TrajectoryStatus.COMPLETED:
                    self.posd_target[j] = self.posd_setpoint[j]
            except BackendError as exc:
                problems.append(f"joint {j} ({self.names[j]}) not given back its {mode.value} mode: {exc}")
        try:
            position = self.backend.read().position
        except BackendError:
            position = self.reading.position
        run.result = TrajectoryResult(status=status, reason="; ".join([reason, *problems] if reason else problems),
                                      point=run.point, position=position, started=run.started,
                                      duration=time.time() - run.started, id=run.request.id)
        log.info("%s: trajectory %r %s at point %d/%d%s", self.base_key, run.request.id, status.value, run.point,
                 len(run.plan.times), f": {run.result.reason}" if run.result.reason else "")
        run.ended.set()

    def _supersede(self, joints: list[int], why: str) -> None:
        """Another command to a joint of the running trajectory stops it first."""
        if self._run is not None and set(joints) & set(self._run.plan.joints):
            self._end(TrajectoryStatus.STOPPED, f"{self.base_key}: stopped by {why}")

    def _warn(self, what: str, text: str) -> None:
        now = time.monotonic()
        if now - self._warned.get(what, 0.0) > 1.0:
            self._warned[what] = now
            log.warning("%s", text)

    # -- commands shared by RPC and the stream ---------------------------------------------------
    def _joints(self, joints: Sequence[int] | None) -> list[int]:
        if joints is None:
            return list(range(self.dof))
        out = []
        for j in joints:
            if isinstance(j, bool) or not isinstance(j, (int, np.integer)) or not 0 <= j < self.dof:
                raise RpcError(f"{self.base_key}: joint {j!r} is not an index in 0..{self.dof - 1}")
            out.append(int(j))
        if len(set(out)) != len(out):
            raise RpcError(f"{self.base_key}: joint indices {out} repeat")
        return out

    def _values(self, values: Any, joints: list[int]) -> np.ndarray:
        try:
            vals = np.asarray(values, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            raise RpcError(f"{self.base_key}: values {values!r} are not numbers") from None
        if len(vals) != len(joints):
            raise RpcError(f"{self.base_key}: {len(vals)} values for {len(joints)} joints")
        return vals

    def command(self, mode: Mode | str, values: Any, joints: Sequence[int] | None = None) -> None:
        """Apply references in `mode` to `joints` (all when None); raise RpcError if refused."""
        try:
            mode = Mode(mode)
        except ValueError:
            raise RpcError(f"{self.base_key}: unknown mode {mode!r}; modes: "
                           f"{', '.join(m.value for m in Mode)}") from None
        idx = self._joints(joints)
        vals = self._values(values, idx)
        with self._lock:
            self._refuse(idx)
            self._supersede(idx, f"a {mode.value} command to joints {idx}")
            for j in idx:
                if self.modes[j] != mode:
                    raise RpcError(f"{self.base_key}: joint {j} ({self.names[j]}) is in {self.modes[j].value} "
                                   f"mode, not {mode.value}; use 'set icmd cmod {j} {mode.value}'")
            try:
                if mode == Mode.IDL:
                    raise RpcError(f"{self.base_key}: idl takes no references")
                self.backend.check_limits(mode, vals, idx)
                if mode == Mode.POSD:
                    self.posd_target[idx] = vals
                elif mode == Mode.TORQ:
                    self.torque_ref[idx] = vals
                else:
                    self.backend.write(mode, vals, idx)
                    if mode == Mode.POS:
                        self.pos_target[idx] = vals
            except BackendError as exc:
                raise RpcError(f"{self.base_key}: {exc}") from None

    def _on_command(self, cmd: JointCommand) -> None:
        """Zenoh's thread must not block: commands wait for the next control period."""
        self._inbox.append((time.monotonic(), cmd))

    def _apply_stream(self) -> None:
        while self._inbox:
            arrived, cmd = self._inbox.popleft()
            try:
                self.command(cmd.mode, cmd.values, cmd.joints)
            except RpcError as exc:
                self.rejected += 1
                self._warn("stream", f"refused a command on {self.base_key}/command: {exc} "
                                     f"[{self.rejected} refused so far]")
                continue
            self._stream_joints.update(self._joints(cmd.joints))
            self._last_stream = max(self._last_stream, arrived)

    def _set_mode(self, j: int, mode: Mode) -> None:
        self.backend.set_mode(j, mode)
        here = float(self.backend.read().position[j])
        self.modes[j] = mode
        self.pos_target[j] = self.posd_target[j] = self.posd_setpoint[j] = here
        self.torque_ref[j] = 0.0
        self._stream_joints.discard(j)

    def set_mode(self, j: int, mode: str) -> None:
        """`fidl` is YARP's force idle: idle that also clears a latched fault (the back end
        recovers when a faulted joint is set idle); the board's latch is cleared once the back
        end reports the joint healthy."""
        (j,) = self._joints([j])
        try:
            mode = Mode.IDL if mode == FORCE_IDLE else Mode(mode)
        except ValueError:
            raise RpcError(f"unknown mode {mode!r}; modes: {', '.join(m.value for m in Mode)}") from None
        with self._lock:
            if self.estop.engaged:
                self._refuse([j], "mode changes")
            if j in self.faults and mode != Mode.IDL:
                raise RpcError(f"{self.base_key}: joint {j} ({self.names[j]}) is faulted: {self.faults[j]}; "
                               f"'set icmd cmod {j} fidl' resets it")
            self._supersede([j], f"a change of joint {j} to {mode.value} mode")
            try:
                self._set_mode(j, mode)
            except BackendError as exc:
                raise RpcError(f"{self.base_key}: {exc}") from None
            if j in self.faults:
                if (still := self.backend.faults().get(j)) is not None:
                    raise RpcError(f"{self.base_key}: joint {j} ({self.names[j]}) is still faulted: {still}")
                log.info("%s: joint %d (%s) recovered by fidl (was: %s); idle", self.base_key, j, self.names[j],
                         self.faults.pop(j))
                self._reported.discard(j)

    def motion_done(self, j: int) -> bool:
        with self._lock:
            if self.modes[j] != Mode.POS:
                return True
            r = self.reading
            return bool(abs(r.position[j] - self.pos_target[j]) <= self.done_tolerance and abs(r.velocity[j]) < 1.0)

    def stop(self, joints: Sequence[int] | None = None) -> None:
        """Hold the measured position on `joints` (served during an estop or a fault too)."""
        with self._lock:
            idx = self._joints(joints)
            self._supersede(idx, "stop")
            self._hold(idx)

    def _hold(self, joints: list[int], quick_stopped: set[int] = frozenset()) -> None:
        """Each joint holds where it is: `pos` as its target, `posd` its setpoint (re-entered when the
        hardware was quick-stopped, which leaves a drive deaf to setpoints); `vel` and `torq`
        switch to `posd` at the measured position, as the watchdog does. A faulted joint gets
        its targets only (its hardware refuses commands)."""
        try:
            here = self.backend.read().position
        except BackendError:
            here = self.reading.position
        for j in joints:
            try:
                if self.modes[j] == Mode.POS:
                    self.pos_target[j] = float(np.clip(here[j], self.joints[j].lower, self.joints[j].upper))
                    if j not in self.faults:
                        self.backend.write(Mode.POS, [self.pos_target[j]], [j])
                elif self.modes[j] == Mode.POSD and j in quick_stopped and j not in self.faults:
                    self._set_mode(j, Mode.POSD)
                elif self.modes[j] == Mode.POSD:
                    self.posd_target[j] = self.posd_setpoint[j]
                elif self.modes[j] in (Mode.VEL, Mode.TORQ):
                    self._set_mode(j, Mode.POSD)
            except BackendError as exc:
                self._warn(f"hold {j}", f"{self.base_key}: joint {j} ({self.names[j]}) cannot hold: {exc}")
                self.posd_target[j] = self.posd_setpoint[j] = self.pos_target[j] = here[j]
            self._stream_joints.discard(j)

    def set_reference(self, setting: Setting, j: int, value: Any) -> None:
        """A profile setting of joint `j` (`pos` moves' reference speed or acceleration), checked."""
        (j,) = self._joints([j])
        (val,) = self._values([value], [j])
        with self._lock:
            self._refuse([j], "settings")
            try:
                self.backend.check_limits(setting, [val], [j])
                (self.backend.set_ref_speed if setting == Setting.SPEED else self.backend.set_ref_acceleration)(j, val)
            except BackendError as exc:
                raise RpcError(f"{self.base_key}: {exc}") from None

    def _set_references(self, setting: Setting, values: Any) -> None:
        vals = self._values(values, list(range(self.dof)))
        with self._lock:
            for j in range(self.dof):     # every value checked before any is set
                try:
                    self.backend.check_limits(setting, [vals[j]], [j])
                except BackendError as exc:
                    raise RpcError(f"{self.base_key}: {exc}") from None
            for j, val in enumerate(vals):
                self.set_reference(setting, j, val)

    def readings(self) -> JointReading:
        """The back end's reading, refused (naming joint and reason) while any of it is stale."""
        reading = self.backend.read()
        if reading.stale:
            j = min(reading.stale)
            raise RpcError(f"{self.base_key}: no current reading of joint {j} ({self.names[j]}): {reading.stale[j]}")
        return reading

    # -- RPC vocabulary (TEO's joint-level console, yarp-devices/YARP vocabs) -------------------------
    def _fill_vocabulary(self) -> None:
        v = self.vocabulary
        one, all_ = "J V", "(V0 V1 …)"

        def per_joint(getter):  # noqa: ANN001, ANN202
            return lambda j: getter()[self._joints([j])[0]]

        def set_one(mode: Mode):  # noqa: ANN202
            return lambda j, value: self._ok(self.command(mode, [value], [j]))

        def set_all(mode: Mode):  # noqa: ANN202
            return lambda values: self._ok(self.command(mode, values))

        encs = lambda: self.readings().position.tolist()              # noqa: E731
        trqs = lambda: self.readings().torque.tolist()                # noqa: E731
        v.add("get axes", lambda: self.dof, help="number of joints", read=True)
        v.add("get encs", encs, help="joint positions (deg)", read=True)
        v.add("get enc", per_joint(encs), help="joint J position (deg)", args="J", read=True)
        v.add("get encvs", lambda: self.readings().velocity.tolist(), help="joint velocities (deg/s)", read=True)
        v.add("get trqs", trqs, help="joint torques (N·m)", read=True)
        v.add("get trq", per_joint(trqs), help="joint J torque (N·m)", args="J", read=True)
        v.add("get icmd cmds", lambda: [m.value for m in self.modes], help="control modes of all joints", read=True)
        v.add("get icmd cmod", per_joint(lambda: [m.value for m in self.modes]), help="control mode of J", args="J",
              read=True)
        v.add("set icmd cmod", lambda j, mode: self._ok(self.set_mode(j, str(mode))),
              help="set icmd cmod J pos|vel|posd|torq|idl|fidl (fidl resets a drive fault)", args="J MODE")
        v.add("set icmd cmds", self._set_modes, help="one mode per joint", args="(M0 M1 …)")
        v.add("set pos", set_one(Mode.POS), help="move joint J to V deg (pos mode, ref speed/accel)", args=one)
        v.add("set poss", set_all(Mode.POS), help="move all joints (deg, pos mode)", args=all_)
        v.add("set rel", lambda j, dv: self._ok(self.command(Mode.POS, [self.pos_target[self._joints([j])[0]] + self._values([dv], [j])[0]], [j])),
              help="move joint J by V deg (pos mode)", args=one)
        v.add("set posd", set_one(Mode.POSD), help="position direct: joint J to V deg (posd mode)", args=one)
        v.add("set posds", set_all(Mode.POSD), help="position direct for all joints (deg)", args=all_)
        v.add("set vmo", set_one(Mode.VEL), help="velocity move: joint J at V deg/s (vel mode)", args=one)
        v.add("set vmos", set_all(Mode.VEL), help="velocity move for all joints (deg/s)", args=all_)
        v.add("set torq ref", set_one(Mode.TORQ), help="torque reference J V (N·m, torq mode)", args=one)
        v.add("set torq refs", set_all(Mode.TORQ), help="torque references for all joints (N·m)", args=all_)
        v.add("get torq refs", lambda: self.torque_ref.tolist(), help="torque references (N·m)", read=True)
        v.add("set vel", lambda j, s: self._ok(self.set_reference(Setting.SPEED, j, s)),
              help="reference speed of J for pos moves (deg/s, up to its max velocity)", args=one)
        v.add("set vels", lambda values: self._ok(self._set_references(Setting.SPEED, values)),
              help="reference speeds for pos moves (deg/s)", args=all_)
        v.add("set acc", lambda j, a: self._ok(self.set_reference(Setting.ACCELERATION, j, a)),
              help=f"reference acceleration of J (deg/s², up to {ACCELERATION_BOUND:g} × its max velocity)", args=one)
        v.add("set accs", lambda values: self._ok(self._set_references(Setting.ACCELERATION, values)),
              help="reference accelerations (deg/s²)", args=all_)
        v.add("get done", lambda j: self.motion_done(self._joints([j])[0]), help="pos move of J finished?", args="J",
              read=True)
        v.add("get dons", lambda: all(self.motion_done(j) for j in range(self.dof)), help="all pos moves finished?",
              read=True)
        v.add("set stop", lambda j: self._ok(self.stop([j])), help="stop joint J where it is", args="J")
        v.add("set stos", lambda: self._ok(self.stop()), help="stop all joints where they are")
        v.add("get llim", lambda j: [self.joints[self._joints([j])[0]].lower, self.joints[self._joints([j])[0]].upper],
              help="soft position limits of J (deg)", args="J", read=True)
        v.add("get vlim", lambda j: [0.0, self.joints[self._joints([j])[0]].max_velocity],
              help="velocity limits of J (deg/s)", args="J", read=True)
        v.add("get faults", lambda: {str(k): t for k, t in self._faults().items()},
              help="faulted joints and why (latched until 'set icmd cmod J fidl')", read=True)
        v.add("get names", lambda: list(self.names), help="joint names", read=True)

    @staticmethod
    def _ok(_: object = None) -> str:
        return "ok"

    def _set_modes(self, modes: Any) -> str:
        if not isinstance(modes, list) or len(modes) != self.dof:
            raise RpcError(f"{self.base_key}: give {self.dof} modes, e.g. (pos pos pos pos pos pos)")
        for j, mode in enumerate(modes):
            self.set_mode(j, str(mode))
        return "ok"

    def _faults(self) -> dict[int, str]:
        """The latched faults and any the back end reports that the next period will latch."""
        return {**self.backend.faults(), **self.faults}

    def status(self) -> dict[str, Any]:
        run = self._run
        return {"modes": [m.value for m in self.modes], "faults": self._faults(),
                "estop": msgspec.structs.asdict(self.estop) if self.estop.engaged else None,
                "rejected": self.rejected, "watchdog_trips": self.watchdog_trips, "backend": self.backend.kind,
                "trajectory": None if run is None else msgspec.structs.asdict(run.progress(time.monotonic())),
                "hardware": self.backend.status()}
