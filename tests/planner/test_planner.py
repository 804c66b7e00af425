"""The planner between real processes: simulator rollouts over Zenoh, RPC errors, checkpoint/resume."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import uuid
from pathlib import Path

import numpy as np
import pytest
from ruamel.yaml import YAML

from modules.cgda_planner.job import summary_exit_code
from shared.bus import BusSettings, Node, RpcError, free_endpoint
from shared.contracts.planner import PROGRESS_KEY, RPC_KEY, PlannerProgress
from shared.contracts.supervisor import SupervisorClient
from tests.planner.conftest import ORDER, SCENE, wait_for_file
from tests.support import ROOT, Bus, interrupt, wait_until

pytestmark = pytest.mark.timeout(90)


def start_planner(bus: Bus, tmp_path: Path, *extra: str):
    return bus.spawn("-m", "modules.cgda_planner", "--name", "planner", "--scene", SCENE,
                     "--library", str(tmp_path / "library"), "--runs", str(tmp_path / "runs"), *extra,
                     name="planner", ready_timeout=60)      # imports and learns: slow on a loaded machine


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


@pytest.mark.timeout(240)      # ~30 s on a quiet machine, 90 s beside a busy process per core and other suites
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
    seen: list[PlannerProgress] = []

    def decided() -> list[int]:
        return [m.point for m in seen if m.text.startswith("point ") and " decided" in m.text]

    def two_points_decided_and_announced() -> bool:
        seen.extend(iter(lambda: progress.recv(timeout=0), None))
        return len(decided()) >= 2 and len(json.loads(checkpoint.read_text())["steps"]) >= 2
    # the announcements are awaited before the kill: a SIGKILL loses what the planner had published but
    # its Zenoh session had not sent yet, which a loaded machine makes likely (the old premise)
    assert wait_until(two_points_decided_and_announced, 120, step=0.05), [m.text for m in seen]
    planner.send_signal(signal.SIGKILL)
    planner.wait(timeout=5)
    before = json.loads(checkpoint.read_text())["steps"]
    seen.extend(iter(lambda: progress.recv(timeout=0.5), None))
    assert seen[0].points == len(ORDER) and seen[0].action == "PAINT"
    # the checkpoint is written before a point is announced decided, so a kill between the two leaves it ahead,
    # never behind: every point announced as decided is in it, once, with the evaluations it holds up to there.
    # (Progress between announcements also counts the point being evolved, which the checkpoint does not
    # hold: a kill loses those evaluations, and the resumed job redoes that point.)
    assert decided() == list(range(1, len(decided()) + 1)) and len(decided()) <= len(before)
    for m in seen:
        if m.text.startswith("point ") and " decided" in m.text:
            assert m.evaluations == sum(s["evaluations"] for s in before[:m.point]), (m, before)
    checkpointed = sum(s["evaluations"] for s in before)
    assert not (run / "summary.json").exists()

    resumed = start_planner(bus, tmp_path, "--resume", "--exit")
    summary = wait_for_file(run / "summary.json", 120, resumed, bus)
    # --exit: the job's success is the exit code; the plots come after the summary (slow on a loaded machine)
    assert resumed.wait(timeout=60) == 0, bus.output(resumed)[-4000:]
    assert summary["resumed_from_point"] == len(before)
    after = json.loads(checkpoint.read_text())["steps"]
    assert after[: len(before)] == before                         # the decided points were kept, not redone
    assert [s["start"] for s in after] == list(range(len(ORDER)))
    assert summary["success"] and summary["order_painted"]["simulated"] == ORDER
    assert summary["evaluations"] == sum(s["evaluations"] for s in after)
    # continued from the checkpoint, not from zero: this run asked for the evaluations of the points after it
    assert summary["accounting"]["evaluations_asked_this_run"] == summary["evaluations"] - checkpointed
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


@pytest.mark.timeout(240)
def test_the_paint_app_restarts_a_killed_planner_which_resumes_and_ends_the_app_with_the_jobs_code(tmp_path):
    """apps/paint_iet.yaml reduced to its rollout worker and planner, two jobs (seeds 0 and 1) and no
    performing: the planner is SIGKILLed during the second job's evolution; the app's restart policy
    (on-abnormal) starts it again, which skips the job it finished in this app run, resumes the second
    from its checkpoint, and the app exits with the code of both jobs."""
    yaml = YAML()
    app = yaml.load((ROOT / "apps" / "paint_iet.yaml").read_text())
    endpoint, namespace = free_endpoint(), f"t{uuid.uuid4().hex[:8]}"
    app["zenoh"] = {"listen": endpoint, "namespace": namespace}
    app["modules"] = [m for m in app["modules"] if m["id"] in ("worker", "planner")]
    planner = app["modules"][1]
    assert planner["restart"] == "on-abnormal"
    planner["needs"] = ["worker"]
    planner["parameters"].update({"runs": str(tmp_path / "runs"), "library": str(tmp_path / "library"),
                                  "order": ORDER, "no-perform": True, "jobs": ["seed=0", "seed=1"]})
    path = tmp_path / "paint_iet.yaml"
    with path.open("w") as f:
        yaml.dump(app, f)
    log = (tmp_path / "supervisor.out").open("w")
    sup = subprocess.Popen([sys.executable, "-m", "modules.supervisor", str(path), "--run-dir", str(tmp_path / "app")],
                           cwd=ROOT, stdout=log, stderr=subprocess.STDOUT)
    output = (tmp_path / "supervisor.out").read_text
    second = lambda: list((tmp_path / "runs").glob("PAINT-iet-cmaes-s1-*/checkpoint.json"))   # noqa: E731
    try:
        settings = BusSettings(mode="client", connect=(endpoint,), listen=(), namespace=namespace, connect_timeout=30)
        with Node("tclient", settings, presence=False) as node:
            assert wait_until(lambda: second() or sup.poll() is not None, 100, step=0.02), output()
            assert sup.poll() is None, output()
            os.kill(SupervisorClient(node, timeout=5).status().module("planner").pid, signal.SIGKILL)
        (checkpoint,) = second()
        before = json.loads(checkpoint.read_text())["steps"]
        sup.wait(timeout=120)
    finally:
        interrupt(sup, 15)
        log.close()
    out = output()
    assert "planner exited with code 137; restart 1 of 3 within 600 s" in out, out[-4000:]
    (first,) = (tmp_path / "runs").glob("PAINT-iet-cmaes-s0-*/summary.json")          # done once, not redone
    assert f"job {first.parent.name} ended before this planner's restart" in out, out[-4000:]
    summaries = [json.loads(first.read_text()), json.loads((checkpoint.parent / "summary.json").read_text())]
    codes = [summary_exit_code(s) for s in summaries]
    assert sup.returncode == (0 if codes == [0, 0] else 3 if set(codes) <= {0, 3} else 1), (codes, out[-4000:])
    after = json.loads(checkpoint.read_text())["steps"]
    assert summaries[1]["resumed_from_point"] == len(before) and after[: len(before)] == before
    # the evaluations continue from the checkpoint's, not from zero
    assert summaries[1]["evaluations"] == sum(s["evaluations"] for s in after)
    assert summaries[1]["accounting"]["evaluations_asked_this_run"] == \
        summaries[1]["evaluations"] - sum(s["evaluations"] for s in before)
    assert [s["start"] for s in after] == list(range(len(ORDER)))
    assert "main module planner ended: stopping the app with its exit code" in out
