"""The planner between real processes: simulator rollouts over Zenoh, RPC errors, checkpoint/resume."""
from __future__ import annotations

import json
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from shared.contracts.planner import PROGRESS_KEY, RPC_KEY, PlannerProgress
from shared.bus import RpcError
from tests.planner.conftest import ORDER, SCENE, wait_for_file
from tests.support import Bus, wait_until

pytestmark = pytest.mark.timeout(90)


def start_planner(bus: Bus, tmp_path: Path, *extra: str):
    return bus.spawn("-m", "modules.cgda_planner", "--name", "planner", "--scene", SCENE,
                     "--library", str(tmp_path / "library"), "--runs", str(tmp_path / "runs"), *extra,
                     name="planner", ready_timeout=20)


def test_bad_requests_get_clear_errors_and_the_planner_keeps_serving(bus, tmp_path, paint_demos):
    start_planner(bus, tmp_path)
    rpc = bus.node().client(RPC_KEY, timeout=10)
    with pytest.raises(RpcError, match="action library .* is empty; learn an action first"):
        rpc.call("execute", "PAINT")
    bad = tmp_path / "bad.csv"
    bad.write_text("t [s],painted [%]\n0,1\n0.04,oops\n")
    with pytest.raises(RpcError, match=r"bad.csv:3: 'oops' is not a number"):
        rpc.call("learn", "BAD", str(bad))
    with pytest.raises(RpcError, match="no such file or folder"):
        rpc.call("learn", "BAD", str(tmp_path / "missing"))
    learned = rpc.call("learn", "PAINT", str(paint_demos))
    assert learned["features"] == ["painted", "painted_Y", "painted_Z"]
    assert learned["discarded"] == [str(paint_demos / "paint-06.csv")]   # the wrong repetition
    assert rpc.call("actions") == ["PAINT"]
    with pytest.raises(RpcError, match=r"no action 'WAVE' \(have \['PAINT'\]\)"):
        rpc.call("execute", "WAVE")
    with pytest.raises(RpcError, match=r"joints \[7\] are out of range for rightArm, which has joints 0..5"):
        rpc.call("execute", "PAINT", "--joints", [0, 1, 7])
    with pytest.raises(RpcError, match="--arm 'tail'"):
        rpc.call("execute", "PAINT", "--arm", "tail")
    with pytest.raises(RpcError, match="--optimizer"):
        rpc.call("execute", "PAINT", "--optimizer", "annealing")
    with pytest.raises(RpcError, match="unknown option '--speed'"):
        rpc.call("execute", "PAINT", "--speed", 2)
    ranking = rpc.call("recognize", str(paint_demos / "paint-01.csv"))
    assert ranking[0]["action"] == "PAINT"
    assert rpc.call("job") == {"state": "idle"}
    assert not list((tmp_path / "runs").glob("PAINT-*"))          # nothing was started


@pytest.mark.timeout(120)
def test_a_killed_planner_resumes_from_its_checkpoint(bus, tmp_path, paint_demos):
    bus.spawn("-m", "modules.rollout_worker", "--name", "sim", "--scene", SCENE, name="sim",
              ready_timeout=30)
    planner = start_planner(bus, tmp_path, "--learn", "PAINT", str(paint_demos))
    node = bus.node()
    progress = node.subscriber(PROGRESS_KEY, PlannerProgress, depth=256, latched=False)
    reply = node.client(RPC_KEY, timeout=10).call("execute", "PAINT", "--strategy", "iet", "--epsilon", 5,
                                                  "--perform", False, "--seed", 1)
    run = Path(reply["run"])
    checkpoint = run / "checkpoint.json"
    assert wait_until(lambda: checkpoint.exists() and len(json.loads(checkpoint.read_text())["steps"]) >= 2, 60)
    planner.send_signal(signal.SIGKILL)
    planner.wait(timeout=5)
    before = json.loads(checkpoint.read_text())["steps"]
    seen = [m for m in iter(lambda: progress.recv(timeout=0.2), None)]
    assert seen and seen[0].points == len(ORDER) and seen[0].action == "PAINT"
    # the checkpoint is written before a point is announced decided, so a kill between the two leaves it ahead,
    # never behind: every point announced as decided is in it
    decided = [m.point for m in seen if m.text.startswith("point ") and " decided" in m.text]
    assert decided and max(decided) <= len(before)
    assert not (run / "summary.json").exists()

    resumed = start_planner(bus, tmp_path, "--resume", "--exit")
    summary = wait_for_file(run / "summary.json", 60, resumed, bus)
    assert resumed.wait(timeout=15) == 0                           # --exit: the job's success is the exit code
    assert summary["resumed_from_point"] == len(before)
    after = json.loads(checkpoint.read_text())["steps"]
    assert after[: len(before)] == before                         # the decided points were kept, not redone
    assert [s["start"] for s in after] == list(range(len(ORDER)))
    assert summary["success"] and summary["order_painted"]["simulated"] == ORDER
    assert summary["evaluations"] == sum(s["evaluations"] for s in after)
    assert summary["rollout_workers"] == ["teoSim/rollout/sim"]
    for png in ("features.png", "fitness.png", "time_per_point.png"):
        assert (run / png).stat().st_size > 1000
    assert np.isfinite(summary["max_error"]) and "performed" not in summary


def test_cgda_plan_execute_follows_the_job_and_exits_with_its_code(bus, tmp_path, paint_demos):
    bus.spawn("-m", "modules.rollout_worker", "--name", "sim", "--scene", SCENE, name="sim",
              ready_timeout=30)
    start_planner(bus, tmp_path, "--learn", "PAINT", str(paint_demos))
    cli = [sys.executable, "-c", "from modules.cli import main; main()", "plan"]
    where = ["--connect", bus.endpoint, "--namespace", bus.namespace]
    done = subprocess.run([*cli, "execute", "PAINT", "--epsilon", "8", "--no-perform", "--seed", "2", *where],
                          env=bus.env(), capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "success: the 4 demonstrated squares painted, in the demonstrated order" in done.stdout
    run = Path(done.stdout.split("run folder ", 1)[1].split()[0])
    assert json.loads((run / "summary.json").read_text())["order_painted"] == {"simulated": ORDER}
    job = json.loads(subprocess.run([*cli, "job", *where], env=bus.env(), capture_output=True, text=True,
                                    timeout=20).stdout)
    assert job["state"] == "done" and job["exit_code"] == 0 and job["points"] == len(ORDER)
    refused = subprocess.run([*cli, "execute", "PAINT", "--joints", "0,9", *where], env=bus.env(),
                             capture_output=True, text=True, timeout=20)
    assert refused.returncode == 1 and "joints [9] are out of range" in refused.stderr
