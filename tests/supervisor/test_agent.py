"""Modules on another host: a `cgda agent` behind a second Zenoh router linked to the supervisor's.

Always on loopback (two routers, two ports); and, as root, across two network namespaces joined by
a veth pair, the supervisor's router in one and the agent with its rollout workers only in the other.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import uuid
from pathlib import Path
from typing import Callable, Iterator

import numpy as np
import psutil
import pytest

from modules.supervisor.app import AppError, load_app
from shared.bus import RpcError, free_endpoint
from shared.contracts.agent import AgentClient
from shared.contracts.rollouts import RolloutPool, RolloutRequest
from tests.supervisor.conftest import COUNTER, ROOT, Bus
from tests.support import interrupt, wait_until

pytestmark = pytest.mark.timeout(40)
WORKERS = ["teoSim/rollout/w0", "teoSim/rollout/w1"]


def batch(n: int) -> RolloutRequest:
    pts = np.random.default_rng(1).uniform(-20, 20, (n, 16, 3))
    return RolloutRequest(part="rightArm", joints=[0, 1, 3], points=pts, start=np.zeros(6))


class AgentProcess:
    """`python -m modules.supervisor.agent`, optionally inside a network namespace; ended by pid."""

    def __init__(self, log_dir: Path, *flags: str, netns: str | None = None) -> None:
        wrap = ["ip", "netns", "exec", netns] if netns else []
        self.log_dir = log_dir
        self.proc = subprocess.Popen([*wrap, sys.executable, "-m", "modules.supervisor.agent", "--log-dir",
                                      str(log_dir), *flags], cwd=ROOT, stdout=subprocess.DEVNULL,
                                     stderr=subprocess.DEVNULL)

    def end(self) -> None:
        interrupt(self.proc, 10)


@pytest.fixture
def agent(bus: Bus, tmp_path: Path) -> Iterator[Callable[..., AgentProcess]]:
    """agent(host) starts an agent for `host` on a fresh loopback port, linked to this test's router."""
    started: list[AgentProcess] = []

    def start(host: str = "h2") -> AgentProcess:
        started.append(AgentProcess(tmp_path / f"agent-{host}", "--host", host, "--listen", free_endpoint(),
                                    "--connect", bus.endpoint, "--namespace", bus.namespace))
        return started[-1]

    yield start
    for a in started:
        a.end()


def _pid(line: str) -> int:
    return int(line.rsplit("pid ", 1)[1].rstrip(")"))


def test_a_module_on_another_host_starts_logs_restarts_and_stops_and_its_workers_join_the_pool(
        supervise, agent, bus) -> None:
    run = supervise(f"""
hosts: {{h2: {{timeout: 15}}}}
modules:
  - id: remote
    command: [python, {COUNTER}, --name, remote, --period, '0.05']
    host: h2
    restart: on-failure
    backoff: 0.1
  - id: w0
    module: rollout_worker
    host: h2
    ready: {{timeout: 30}}
  - id: w1
    module: rollout_worker
    host: h2
    ready: {{timeout: 30}}
""")
    run.wait_for("router on", timeout=30)   # a loaded machine imports slowly
    agent("h2")
    run.wait_for("all 3 modules ready", timeout=35)
    first = _pid(run.lines[run.index("started remote on h2")])
    with bus.client() as client:
        presence = client.watch_presence()
        rows = {row["id"]: row for row in client.client("supervisor/rpc").call("status")["modules"]}
        assert rows["remote"]["host"] == "h2" and rows["remote"]["pid"] == first
        log = run.run_dir / "logs" / "remote.log"
        assert wait_until(lambda: "running (prefix teoSim" in log.read_text(), 5), log.read_text()
        assert f"started pid {first} on h2" in log.read_text()
        assert any(line.startswith("[remote] ") and "running (prefix teoSim" in line for line in run.lines)
        far = AgentClient(client, "h2")
        assert any("running (prefix teoSim" in line for line in far.logs("remote"))
        with pytest.raises(RpcError, match="host h2: program 'no-such-program' not found on PATH"):
            far.spawn("t0", "x", ["no-such-program"], {})

        os.kill(first, signal.SIGKILL)      # started by our agent on this machine: ours to end
        run.wait_for("remote exited with code 137; restart 1 of 5")
        starts = lambda: [line for line in run.lines if "started remote on h2" in line]   # noqa: E731
        assert wait_until(lambda: len(starts()) == 2, 5), run.output
        second = _pid(starts()[1])
        assert presence.wait(lambda alive: "remote" in alive, 10), run.output
        row = next(r for r in client.client("supervisor/rpc").call("status")["modules"] if r["id"] == "remote")
        assert (row["pid"], row["restarts"], row["last_exit"]) == (second, 1, 128 + 9)
        assert not psutil.pid_exists(first)

        pool = RolloutPool(client)
        assert wait_until(lambda: pool.workers() == WORKERS, 10), pool.workers()
        reply = pool.run(batch(256))
        assert reply.xyz.shape == (256, 16, 3) and set(reply.workers) == set(WORKERS)

        pids = [second, *(_pid(run.lines[run.index(f"started {w} on h2")]) for w in ("w0", "w1"))]
        assert client.client("supervisor/rpc").call("stop") == "stopping"
    assert run.wait_exit() == 0
    assert "stopped remote" in run.output and "stopped w0" in run.output
    assert not [p for p in pids if psutil.pid_exists(p)]
    assert "exited with code" in log.read_text().splitlines()[-1]


def test_a_lost_agent_fails_its_modules_and_takes_them_down(supervise, agent) -> None:
    run = supervise(f"""
hosts: {{h2: {{}}}}
modules:
  - id: remote
    command: [python, {COUNTER}, --name, remote, --period, '0.05']
    host: h2
""")
    run.wait_for("router on", timeout=30)   # a loaded machine imports slowly
    host = agent("h2")
    run.wait_for("all 1 modules ready", timeout=20)
    pid = _pid(run.lines[run.index("started remote on h2")])
    host.proc.kill()                          # SIGKILL: no chance to stop what it started
    assert run.wait_exit() == 1               # nothing left running, and not with code 0
    assert "the agent of host h2 is gone: counted as exited" in run.output
    assert "remote exited with code 1" in run.output
    assert wait_until(lambda: not psutil.pid_exists(pid), 5), "the module outlived its agent"


def test_a_host_without_an_agent_fails_the_start_saying_how_to_start_one(supervise, bus) -> None:
    run = supervise(f"""
hosts: {{ghost: {{timeout: 0.5}}}}
modules:
  - id: spook
    command: [python, {COUNTER}, --name, spook]
    host: ghost
""")
    assert run.wait_exit() == 1
    assert "spook: no agent for host ghost answers on agent/ghost/rpc within 0.5 s" in run.output
    assert f"cgda agent --host ghost --connect {bus.endpoint} --namespace {bus.namespace}" in run.output


def test_an_unknown_host_in_an_app_file_is_named_with_its_line(tmp_path: Path) -> None:
    app = tmp_path / "app.yaml"
    app.write_text(f"name: t\nhosts: {{pc2: {{}}}}\nmodules:\n  - id: a\n    command: [python, {COUNTER}]\n"
                   f"    host: pc9\n")
    with pytest.raises(AppError) as err:
        load_app(app)
    assert err.value.problems == [f"{app}:6: modules.a.host: unknown host 'pc9' (hosts: pc2)"]


# -- two hosts: network namespaces joined by a veth pair -------------------------------------------
def _ip(*args: str) -> None:
    subprocess.run(["ip", *args], check=True, capture_output=True, text=True, timeout=10)


@pytest.fixture
def two_hosts() -> Iterator[tuple[str, str, str]]:
    """(namespace A, namespace B, A's address): two fresh network namespaces, each with its loopback
    up, joined by a veth pair on 10.231.X.1/30 (A) and .2 (B); deleted at the end."""
    tag = uuid.uuid4().hex[:6]
    a, b, subnet = f"cgdaA{tag}", f"cgdaB{tag}", int(tag, 16) % 250
    try:
        _ip("netns", "add", a)
    except (OSError, subprocess.CalledProcessError) as exc:
        pytest.skip(f"network namespaces cannot be made here (needs root and `ip netns`): "
                    f"{getattr(exc, 'stderr', '') or exc}")
    try:
        _ip("netns", "add", b)
        _ip("link", "add", f"va{tag}", "netns", a, "type", "veth", "peer", "name", f"vb{tag}", "netns", b)
        for ns, dev, host in ((a, f"va{tag}", 1), (b, f"vb{tag}", 2)):
            _ip("-n", ns, "addr", "add", f"10.231.{subnet}.{host}/30", "dev", dev)
            _ip("-n", ns, "link", "set", dev, "up")
            _ip("-n", ns, "link", "set", "lo", "up")
        yield a, b, f"10.231.{subnet}.1"
    finally:
        for ns in (a, b):
            subprocess.run(["ip", "netns", "del", ns], capture_output=True, timeout=10)


PROBE = """\
import time, numpy as np
from shared.bus import Node
from shared.contracts.rollouts import RolloutPool, RolloutRequest
with Node('probe') as node:
    pool = RolloutPool(node)
    deadline = time.monotonic() + 10
    while len(pool.workers()) < 2 and time.monotonic() < deadline:
        time.sleep(0.1)
    reply = pool.run(RolloutRequest(part='rightArm', joints=[0, 1, 3], start=np.zeros(6),
                                    points=np.random.default_rng(1).uniform(-20, 20, (256, 16, 3))))
    print('probe answered', reply.xyz.shape[0], 'by', ' '.join(sorted(set(reply.workers))), flush=True)
"""


@pytest.mark.timeout(60)
def test_rollout_workers_on_another_network_host_answer_the_pool(two_hosts, tmp_path: Path) -> None:
    """The supervisor and the pool (its main module, `probe`) in namespace A; the agent and both
    workers in B, which reaches A only over the veth; the agent's router listens on B's loopback."""
    ns_a, ns_b, address = two_hosts
    endpoint, namespace = f"tcp/{address}:7447", f"t{uuid.uuid4().hex[:8]}"
    app = tmp_path / "app.yaml"
    app.write_text(f"""name: hosts
zenoh: {{listen: '{endpoint}', namespace: {namespace}}}
hosts: {{h2: {{timeout: 15}}}}
main: probe
modules:
  - {{id: w0, module: rollout_worker, host: h2, ready: {{timeout: 30}}}}
  - {{id: w1, module: rollout_worker, host: h2, ready: {{timeout: 30}}}}
  - id: probe
    needs: [w0, w1]
    ready: {{presence: false}}
    command:
      - python
      - -c
      - |
{textwrap.indent(PROBE, " " * 8)}""")
    far = AgentProcess(tmp_path / "agent", "--host", "h2", "--connect", endpoint, "--namespace", namespace,
                       netns=ns_b)
    run = subprocess.Popen(["ip", "netns", "exec", ns_a, sys.executable, "-m", "modules.supervisor", str(app),
                            "--run-dir", str(tmp_path / "run")], cwd=ROOT, stdout=subprocess.PIPE,
                           stderr=subprocess.STDOUT, text=True)
    try:
        output, _ = run.communicate(timeout=50)
        assert run.returncode == 0, output
        assert "probe answered 256 by teoSim/rollout/w0 teoSim/rollout/w1" in output
        assert "started w0 on h2" in output and (tmp_path / "agent" / "w0.log").is_file()
    finally:
        if run.poll() is None:
            run.send_signal(signal.SIGINT)
            run.communicate(timeout=15)
        far.end()
