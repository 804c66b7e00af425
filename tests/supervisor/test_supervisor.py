"""The supervisor between real processes over real Zenoh: order, readiness, restarts, stopping, ls."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest

from shared.contracts.supervisor import ACTIVE, STATES, SupervisorClient
from tests.support import wait_until

ROOT = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.timeout(40)
CGDA = [sys.executable, "-c", "from modules.cli import main; main()"]


def statuses(client) -> dict[str, dict]:
    reply = client.client("supervisor/rpc", timeout=2.0).call("status")
    return {row["id"]: row for row in reply["modules"]}


def test_modules_start_in_dependency_order_after_each_is_ready(supervise, counter) -> None:
    run = supervise(f"""
modules:
  - id: top
    command: {counter('top')}
    needs: [middle]
  - id: middle
    command: {counter('middle', '--configure-delay', '0.4')}
    needs: [base]
  - id: base
    command: {counter('base')}
    ready: {{keys: [teoSim/base/count]}}
""")
    run.wait_for("all 3 modules ready")
    assert run.index("base ready") < run.index("started middle")
    assert run.index("middle ready") < run.index("started top")
    assert run.index("[middle]") < run.index("started top")     # middle's own output came before top began
    logs = run.run_dir / "logs"
    assert "running (prefix teoSim" in (logs / "middle.log").read_text()
    assert (run.run_dir / "supervisor.log").is_file()


def test_a_readiness_timeout_fails_clearly_and_stops_what_was_started(supervise, counter) -> None:
    run = supervise(f"""
modules:
  - id: first
    command: {counter('first')}
  - id: mute
    command: {counter('mute')}
    needs: [first]
    ready: {{keys: [teoSim/nobody/publishes/this], timeout: 0.8}}
""")
    first_pid = int(run.lines[run.wait_for("started first")].rsplit("pid ", 1)[1].rstrip(")"))
    assert run.wait_exit() == 1
    error = run.lines[run.index("start failed")]
    assert "mute not ready within 0.8 s" in error and "a sample on teoSim/nobody/publishes/this" in error
    assert run.index("stopped mute") < run.index("stopped first")
    assert not psutil.pid_exists(first_pid)


def test_a_slow_module_times_out_on_presence(supervise, counter) -> None:
    run = supervise(f"""
modules:
  - id: slow
    command: {counter('slow', '--configure-delay', '10')}
    ready: {{timeout: 3}}
    stop_timeout: 0.3
""")
    # 3 s: past its imports even on a loaded machine, so the stop finds it configuring (a SIGINT
    # during the imports would end it at once, with -2)
    assert run.wait_exit() == 1
    assert "slow not ready within 3 s: still waiting for presence @alive/slow" in run.output
    assert "stopped slow (exit code -9)" in run.output      # deaf to SIGINT/SIGTERM while configuring


def test_ctrl_c_during_start_stops_what_was_started(supervise, counter) -> None:
    run = supervise(f"""
modules:
  - id: slow
    command: {counter('slow', '--configure-delay', '3')}
    stop_timeout: 0.3
""")
    pid = int(run.lines[run.wait_for("started slow")].rsplit("pid ", 1)[1].rstrip(")"))
    run.proc.send_signal(signal.SIGINT)
    assert run.wait_exit() == 0
    assert "stopped slow" in run.output and not psutil.pid_exists(pid)


def test_a_busy_router_port_fails_clearly(supervise, counter) -> None:
    first = supervise(f"modules:\n  - id: one\n    command: {counter('one')}\n")
    first.wait_for("all 1 modules ready")
    second = supervise(f"modules:\n  - id: two\n    command: {counter('two')}\n")
    assert second.wait_exit() == 1
    assert "cannot open a Zenoh session" in second.output and "started two" not in second.output


def test_a_sigkilled_module_is_back_within_2_s_and_counted(supervise, counter, bus) -> None:
    run = supervise(f"""
modules:
  - id: victim
    command: {counter('victim')}
    restart: on-failure
    backoff: 0.1
""")
    run.wait_for("all 1 modules ready")
    with bus.client() as client:
        presence = client.watch_presence()
        before = statuses(client)["victim"]
        assert before["alive"] and before["restarts"] == 0
        killed = time.monotonic()
        os.kill(before["pid"], signal.SIGKILL)
        assert presence.wait(lambda alive: "victim" not in alive, 2.0), run.output
        assert presence.wait(lambda alive: "victim" in alive, 5.0), run.output
        back_after = time.monotonic() - killed
        after = statuses(client)["victim"]
        assert after["restarts"] == 1 and after["pid"] != before["pid"] and after["last_exit"] == 128 + 9
        assert back_after < 2.0, f"back after {back_after:.2f} s (the requirement is 2 s):\n{run.output}"
        assert "victim exited with code 137; restart 1 of 5" in run.output
        # a restart on request is counted too, and the old process is gone
        assert client.client("supervisor/rpc").call("restart", "victim") == "restarting victim"
        assert presence.wait(lambda alive: "victim" not in alive, 5.0)
        assert presence.wait(lambda alive: "victim" in alive, 5.0)
        assert statuses(client)["victim"]["restarts"] == 2
        assert not psutil.pid_exists(after["pid"])
        assert client.client("supervisor/rpc").call("stop") == "stopping"
    assert run.wait_exit() == 0 and "stopped victim" in run.output


def test_restarts_back_off_exponentially_and_a_spent_budget_stops_the_app(supervise, counter) -> None:
    run = supervise(f"""
modules:
  - id: steady
    command: {counter('steady')}
  - id: crashy
    command: {counter('crashy', '--exit-after', '10', '--exit-code', '3')}
    restart: on-failure
    max_restarts: 2
    backoff: 0.05
""")
    # on_give_up defaults to stop-app: the app ends although `steady` still runs, never with a dead module
    assert run.wait_exit(30) == 1
    assert "crashy exited with code 3; restart 1 of 2 within 60 s, in 0.05 s" in run.output
    assert "crashy exited with code 3; restart 2 of 2 within 60 s, in 0.1 s" in run.output
    assert ("crashy exited with code 3: 2 restarts within 60 s spent the budget (max_restarts 2); "
            "on_give_up stop-app: stopping the app with exit code 1") in run.output
    assert "stopped steady" in run.output
    assert (run.run_dir / "logs" / "crashy.log").read_text().count("started pid") == 3


@pytest.mark.timeout(60)
def test_the_budget_counts_in_a_sliding_window_and_mark_failed_lets_the_app_go_on(
        supervise, counter, bus, tmp_path) -> None:
    """`spaced` crashes further apart than its window: restarted on and on with a budget of 1. `burst`
    crashes within its window: given up, marked failed, its dependent marked, the app goes on. `vanishing`
    cannot start again (its program is gone): each failed start is one more failure for the policy."""
    program, go = tmp_path / "vanishing.sh", tmp_path / "go"
    program.write_text(f"#!/bin/sh\nwhile [ ! -e {go} ]; do sleep 0.05; done\nexit 4\n")
    program.chmod(0o755)
    run = supervise(f"""
modules:
  - id: spaced
    command: {counter('spaced', '--exit-after', '20', '--exit-code', '3')}
    restart: on-failure
    max_restarts: 1
    restart_window: 0.8
    backoff: 0.05
  - id: burst
    command: {counter('burst', '--exit-after', '2', '--exit-code', '3')}
    ready: {{presence: false}}
    restart: always
    max_restarts: 2
    backoff: 0.05
    on_give_up: mark-failed
  - id: dependent
    command: {counter('dependent')}
    needs: [burst]
  - id: vanishing
    command: [{program}]
    ready: {{presence: false}}
    restart: on-failure
    max_restarts: 2
    backoff: 0.05
    on_give_up: mark-failed
""")
    run.wait_for("all 4 modules ready", timeout=20)
    program.unlink()
    go.touch()
    run.wait_for("burst exited with code 3: 2 restarts within 60 s spent the budget (max_restarts 2); "
                 "on_give_up mark-failed: marked failed, the app goes on", timeout=20)
    run.wait_for("burst failed: dependent needs it (status: failed_needs)")
    run.wait_for("vanishing exited with code 4; restart 1 of 2 within 60 s")
    run.wait_for("vanishing could not start again (vanishing: cannot start")
    run.wait_for("; restart 2 of 2 within 60 s")
    run.wait_for("No such file or directory): 2 restarts within 60 s spent the budget (max_restarts 2); "
                 "on_give_up mark-failed")
    assert wait_until(lambda: run.output.count("spaced exited with code 3; restart 1 of 1 within 0.8 s") >= 3, 30), \
        run.output
    assert "spaced exited with code 3: " not in run.output            # never given up
    with bus.client() as client:
        status = SupervisorClient(client).status()
    burst, dependent, vanishing = (status.module(i) for i in ("burst", "dependent", "vanishing"))
    assert burst.state == "failed" and burst.restarts == 2 and "spent the budget" in (burst.gave_up or "")
    assert dependent.state == "running" and dependent.failed_needs == ["burst"]
    assert vanishing.state == "failed" and "could not start again" in (vanishing.gave_up or "")
    assert status.module("spaced").state in ACTIVE and status.module("spaced").restarts_in_window <= 1
    assert {m.state for m in status.modules} <= set(STATES)
    run.end()
    assert run.proc.returncode == 0


def test_a_clean_stop_leaves_no_process_behind(supervise, counter) -> None:
    run = supervise(f"""
modules:
  - id: steady
    command: {counter('steady')}
  - id: stubborn
    command: [sh, -c, "trap '' INT TERM; setsid sleep 30 & sleep 30 & wait"]
    needs: [steady]
    ready: {{presence: false}}
    stop_timeout: 0.3
""")
    run.wait_for("all 2 modules ready")
    supervisor = psutil.Process(run.proc.pid)
    deadline = time.monotonic() + 5
    while len(tree := supervisor.children(recursive=True)) < 4 and time.monotonic() < deadline:
        time.sleep(0.05)      # the shell forks its two sleepers just after it starts
    assert len(tree) >= 4, [p.cmdline() for p in tree]
    run.proc.send_signal(signal.SIGTERM)
    assert run.wait_exit() == 0
    assert run.index("stopped stubborn") < run.index("stopped steady")
    gone, alive = psutil.wait_procs(tree, timeout=2)
    assert not alive, [p.cmdline() for p in alive]


def test_the_main_module_ends_the_app_with_its_exit_code(supervise, counter) -> None:
    run = supervise(f"""
main: job
modules:
  - id: service
    command: {counter('service')}
  - id: job
    command: {counter('job', '--exit-after', '5', '--exit-code', '7')}
    needs: [service]
""")
    assert run.wait_exit() == 7
    assert "main module job ended: stopping the app with its exit code 7" in run.output
    assert "stopped service (exit code 0)" in run.output


def test_cgda_ls_shows_a_hand_started_module_that_gets_live_data(supervise, counter, bus) -> None:
    run = supervise(f"""
modules:
  - id: source
    command: {counter('source')}
""")
    run.wait_for("all 1 modules ready")
    env = {k: v for k, v in os.environ.items() if not k.startswith("CGDA_")}
    hand = subprocess.Popen([sys.executable, str(ROOT / "tests" / "supervisor" / "counter.py"), "--name", "hand",
                             "--connect", bus.endpoint, "--namespace", bus.namespace, "--listen-to", "teoSim/source/count"],
                            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        with bus.client() as client:
            assert client.watch_presence().wait(lambda alive: "hand" in alive, 10.0)
            ls = subprocess.run([*CGDA, "ls", "--connect", bus.endpoint,
                                 "--namespace", bus.namespace, "--json"], cwd=ROOT, capture_output=True, text=True,
                                timeout=20)
            assert ls.returncode == 0, ls.stderr
            live = json.loads(ls.stdout)
            assert {"hand", "source", "supervisor"} <= live.keys()
            assert live["hand"]["pid"] == hand.pid and live["hand"]["keys"]["pub"] == ["teoSim/hand/count"]
            assert live["hand"]["keys"]["sub"] == ["teoSim/source/count"]
            deadline = time.monotonic() + 5
            while (received := client.client("hand/rpc").call("status")["received"]) == 0 and time.monotonic() < deadline:
                time.sleep(0.05)
            assert received > 0
    finally:
        hand.send_signal(signal.SIGINT)
        hand.wait(10)


def test_cgda_ls_fails_fast_when_nothing_is_there(bus) -> None:
    started = time.monotonic()
    ls = subprocess.run([*CGDA, "ls", "--connect", bus.endpoint, "--timeout", "0.5"],
                        cwd=ROOT, capture_output=True, text=True, timeout=20)
    assert ls.returncode == 1
    assert f"nothing answers on {bus.endpoint} within 0.5 s" in ls.stderr
    assert time.monotonic() - started < 10


@pytest.mark.timeout(90)
def test_the_demo_app_runs_the_simulator_under_its_control_board(supervise, bus) -> None:
    run = supervise(ROOT / "apps" / "demo_bus.yaml")
    run.wait_for("all 2 modules ready", timeout=60)
    assert run.index("sim ready") < run.index("started control")
    with bus.client() as client:
        encoders = client.client("teoSim/leftArm/rpc", timeout=5.0).call("get", "encs")
        assert len(encoders) == 6 and all(abs(e) < 1.0 for e in encoders)
        assert {row["id"]: row["state"] for row in statuses(client).values()} == {"sim": "running", "control": "running"}
