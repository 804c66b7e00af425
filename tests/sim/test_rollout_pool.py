"""The rollout pool over real simulator workers: load balancing, a worker lost mid-batch, refusals."""
import threading
import time

import numpy as np
import pytest

from shared.contracts.rollouts import RolloutPool, RolloutRequest
from shared.bus import RpcError
from tests.support import Bus, wait_until

WORKERS = ("teoSim/rollout/w0", "teoSim/rollout/w1")


def batch(n: int) -> RolloutRequest:
    pts = np.random.default_rng(1).uniform(-20, 20, (n, 16, 3))
    return RolloutRequest(part="rightArm", joints=[0, 1, 3], points=pts, start=np.zeros(6))


@pytest.mark.timeout(90)
def test_a_batch_is_balanced_and_survives_a_worker_killed_midway(bus: Bus) -> None:
    procs = {name: bus.spawn("-m", "modules.rollout_worker", "--name", name, name=name, ready_timeout=30)
             for name in ("w0", "w1")}
    pool = RolloutPool(bus.node())
    assert wait_until(lambda: pool.workers() == list(WORKERS), 10)   # a young session sees them soon

    reference = pool.run(batch(512))                  # 8 chunks of 64 shared by both workers
    assert len(reference.workers) == 2 * RolloutPool.CHUNKS_PER_WORKER
    assert set(reference.workers) == set(WORKERS)
    assert reference.xyz.shape == (512, 16, 3)

    killer = threading.Timer(0.05, procs["w1"].kill)  # while the chunks are being answered
    t0 = time.monotonic()
    killer.start()
    try:
        survived = pool.run(batch(4096))
    finally:
        killer.cancel()
    assert time.monotonic() - t0 > 0.05                # the kill came before the batch was done
    assert procs["w1"].wait(timeout=5) != 0
    assert survived.xyz.shape == (4096, 16, 3)
    np.testing.assert_allclose(survived.xyz[:512], reference.xyz, atol=1e-9)   # chunk 0 alike whoever served it
    assert survived.workers.count(WORKERS[0]) >= len(survived.workers) // 2

    assert set(pool.run(batch(64)).workers) == {WORKERS[0]}          # the lost worker is looked up no more
    with pytest.raises(RpcError, match="outside"):
        pool.run(RolloutRequest(part="rightArm", joints=[0], points=np.full((64, 1, 1), 400.0)))


def test_a_batch_with_no_worker_fails_clearly(bus: Bus) -> None:
    pool = RolloutPool(bus.node())
    t0 = time.monotonic()
    with pytest.raises(RpcError, match=r"no live rollout workers under teoSim/rollout/\* within 2 s"):
        pool.run(batch(4))
    assert time.monotonic() - t0 < 5
