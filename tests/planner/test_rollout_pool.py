"""The planner's rollout pool against real worker processes: a worker SIGKILLed mid-batch has its
chunk re-dispatched as soon as its liveliness token vanishes, not after the reply timeout."""
from __future__ import annotations

import logging
import threading
import time

import numpy as np
import pytest

from shared.bus import RpcError
from shared.contracts.rollouts import RolloutPool, RolloutReply, RolloutRequest
from tests.support import Bus, wait_until

pytestmark = pytest.mark.timeout(180)

WORKERS = ("w0", "w1", "w2")
TIMEOUT = 60.0
"""The pool's reply timeout: what a dead worker cost before (the batch waited it out)."""


def batch(n: int = 384) -> RolloutRequest:
    """PAINT-like trajectories, with enough substeps that a chunk takes a while (~0.1 s) to roll out."""
    points = np.random.default_rng(7).uniform(-20, 20, (n, 16, 3))
    return RolloutRequest(part="rightArm", joints=[0, 1, 3], points=points, start=np.zeros(6), substeps=40)


def test_a_vanished_worker_has_its_chunk_re_dispatched_at_once(bus: Bus, caplog: pytest.LogCaptureFixture) -> None:
    """Killed mid-batch, the batch completes with the same results well before the reply timeout;
    killed between batches, the next batch does not wait for it (before, a request to its vanished
    key waited the whole timeout for a server), and the log names the worker and chunk. A batch
    above RolloutRequest's size limit is refused before it is decoded."""
    node = bus.node("pool")           # before the workers: a young session's first lookup may miss some
    presence = node.watch_presence()
    procs = {w: bus.spawn("-m", "modules.rollout_worker", "--name", w) for w in WORKERS}
    assert presence.wait(lambda alive: set(WORKERS) <= alive, 60), {w: bus.output(p) for w, p in procs.items()}
    pool = RolloutPool(node, timeout=TIMEOUT, refresh=TIMEOUT)     # no lookup hides a vanished worker
    keys = [f"teoSim/rollout/{w}" for w in WORKERS]
    assert wait_until(lambda: pool.workers() == keys, 10), pool.workers()
    request = batch()
    expected = pool.run(request)                                     # every worker alive: the reference
    assert set(expected.workers) == set(keys)
    caplog.set_level(logging.WARNING, logger="pool")

    result: list[RolloutReply | BaseException] = []

    def run() -> None:
        try:
            result.append(pool.run(request))
        except BaseException as exc:   # handed to the test's thread, which asserts on it
            result.append(exc)

    runner = threading.Thread(target=run, daemon=True)
    runner.start()
    assert wait_until(lambda: pool._dispatch is not None and "teoSim/rollout/w1" in pool._dispatch.assigned,
                      20, step=0.001), "w1 never got a chunk"
    procs["w1"].kill()
    t_kill = time.monotonic()
    runner.join(timeout=TIMEOUT)
    took = time.monotonic() - t_kill
    assert result and isinstance(result[0], RolloutReply), result
    assert took < TIMEOUT / 3, f"the batch took {took:.1f} s after the kill"     # generous: ~1 s when idle
    np.testing.assert_allclose(result[0].xyz, expected.xyz)
    np.testing.assert_allclose(result[0].painted, expected.painted)
    assert result[0].order == expected.order
    assert "teoSim/rollout/w1" not in result[0].workers and len(result[0].workers) == len(expected.workers)

    procs["w2"].kill()                                               # idle, between batches
    t_kill = time.monotonic()
    assert presence.wait(lambda alive: "w2" not in alive, 10)
    assert pool.workers() == ["teoSim/rollout/w0"]                   # forgotten at once, not at a lookup
    again = pool.run(request)
    took_next = time.monotonic() - t_kill
    assert took_next < TIMEOUT / 3, f"the next batch took {took_next:.1f} s after the kill"
    np.testing.assert_allclose(again.xyz, expected.xyz)
    assert set(again.workers) == {"teoSim/rollout/w0"}
    huge = RolloutRequest(part="rightArm", joints=[0, 1], points=np.zeros((35_000, 16, 2)))   # 9 MB
    with pytest.raises(RpcError, match="cgda.RolloutRequest/1 request of 89600.. bytes exceeds its 8388608-byte limit"):
        node.request("teoSim/rollout/w0", huge, RolloutReply, timeout=TIMEOUT)
    lines = [r.getMessage() for r in caplog.records if "re-dispatched" in r.getMessage()]
    assert lines and lines[0].startswith("rollout worker w1 (teoSim/rollout/w1) ") and "chunk" in lines[0], lines
