"""Back ends by name: the controller manager's flags and their validation come from the registry,
and a controller manager process imports only the back end it runs."""
from __future__ import annotations

import contextlib
import inspect
import subprocess
import sys
from pathlib import Path

import pytest

from modules.controller_manager.backends import BACKENDS, PartContext, backend_from
from modules.controller_manager.backends.can import CanBackend
from modules.controller_manager.module import ControllerManager
from modules.supervisor.app import load_app
from shared.robot import load_robot
from tests.controller.hw_sim import SimHardware
from tests.support import ROOT, Bus

pytestmark = pytest.mark.timeout(90)
CAN_STACK = {"can", "canopen", "modules.controller_manager.backends.can", "shared.can.emulated"}
LISTING = ("import atexit, runpy, sys; atexit.register(lambda: print('sys.modules:', *sys.modules, flush=True)); "
           "runpy.run_module('modules.controller_manager', run_name='__main__', alter_sys=True)")
"""`python -c LISTING FLAG…` runs `python -m modules.controller_manager FLAG…` and prints, as it
exits, every module it imported."""


def imported(output: str) -> set[str]:
    """The modules a LISTING process had imported when it exited, from its output."""
    (line,) = [line for line in output.splitlines() if line.startswith("sys.modules: ")]
    return set(line.split()[1:])


def backend_args(*argv: str) -> tuple[str, dict]:
    entry, parameters = backend_from(ControllerManager.parser().parse_args(list(argv)))
    return entry.name, parameters


def test_help_lists_every_back_end_s_flags_without_importing_a_back_end() -> None:
    done = subprocess.run([sys.executable, "-c", LISTING, "--help"], cwd=ROOT, capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == 0, done.stderr
    assert "--backend {sim,can}" in done.stdout
    for flag in ("--interface", "--channel [PART=CHANNEL ...]", "--bitrate", "--sync-period", "--emulate",
                 "--hw-prefix", "(default: 0.02)"):
        assert flag in done.stdout
    for entry in BACKENDS.values():
        group = done.stdout.split(f"--backend {entry.name}:\n", 1)[1].split("\n\n--backend", 1)[0]
        assert all(f"--{p.name}" in group for p in entry.parameters), group
    modules = imported(done.stdout)
    assert "modules.controller_manager.backends.registry" in modules
    assert not modules & (CAN_STACK | {"modules.controller_manager.backends.sim"})


def test_sim_back_end_process_imports_no_can_stack(bus: Bus) -> None:
    hw = SimHardware(bus.node("hwsim"))
    try:
        proc = bus.spawn("-c", LISTING, "--backend", "sim",
                         "--parts", "leftArm", "--no-cartesian", name="controller_manager", ready_timeout=40)
        assert len(bus.node().client("teoSim/leftArm/rpc", timeout=5.0).call("get", "encs")) == 6
        proc.terminate()
        modules = imported(bus.output(proc, wait=10))
    finally:
        hw.close()
    assert "modules.controller_manager.backends.sim" in modules
    assert not modules & CAN_STACK


def test_can_back_end_process_imports_its_stack(bus: Bus) -> None:
    proc = bus.spawn("-c", LISTING, "--backend", "can", "--emulate",
                     "--parts", "leftArm", "--no-cartesian", name="controller_manager", ready_timeout=40)
    proc.terminate()
    assert CAN_STACK <= imported(bus.output(proc, wait=10))


def test_values_are_checked_against_the_chosen_back_end() -> None:
    assert backend_args() == ("sim", {"hw_prefix": None})
    assert backend_args("--backend", "can", "--channel", "leftArm=can3", "rightArm=can2", "--sync-period", "0.01") \
        == ("can", {"interface": "socketcan", "channel": {"leftArm": "can3", "rightArm": "can2"},
                    "bitrate": 1_000_000, "sync_period": 0.01, "emulate": False})
    with pytest.raises(ValueError, match=r"--backend sim takes no --sync-period \(a parameter of --backend can"):
        backend_args("--sync-period", "0.01")
    with pytest.raises(ValueError, match=r"--backend sim takes no --channel .*--backend sim takes no --emulate"):
        backend_args("--backend", "sim", "--channel", "--emulate")
    with pytest.raises(ValueError, match=r"--backend can: --sync-period takes a number, got 'fast'"):
        backend_args("--backend", "can", "--sync-period", "fast")
    with pytest.raises(ValueError, match=r"--backend can: --bitrate takes an integer, got '1.5'"):
        backend_args("--backend", "can", "--bitrate", "1.5")
    with pytest.raises(ValueError, match=r"--backend can: --channel takes PART=CHANNEL words, got \['leftArm'\]"):
        backend_args("--backend", "can", "--channel", "leftArm")


def test_app_file_parameters_are_refused_before_the_back_end_is_loaded(bus: Bus, tmp_path: Path) -> None:
    app = tmp_path / "bad.yaml"
    app.write_text("name: bad\nmodules:\n  - id: cm\n    module: controller_manager\n"
                   "    parameters: {backend: can, emulate: true, sync-period: fast, hw-prefix: teoSim}\n")
    python, run, module, *flags = load_app(app).module("cm").argv()
    assert (run, module) == ("-m", "modules.controller_manager")
    done = subprocess.run([python, "-c", LISTING, *flags], env=bus.env(), cwd=ROOT,
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 1, done.stdout + done.stderr
    assert "--backend can takes no --hw-prefix (a parameter of --backend sim" in done.stderr
    assert "--backend can: --sync-period takes a number, got 'fast'" in done.stderr
    assert not imported(done.stdout) & CAN_STACK


def test_can_back_end_takes_each_part_s_channel(bus: Bus) -> None:
    teo, node = load_robot("teo"), bus.node()
    parameters = BACKENDS["can"].validate({"channel": ["leftArm=can3", "rightArm=can2"]})
    with contextlib.ExitStack() as stack:
        right = CanBackend.for_part(PartContext(teo.part("rightArm"), node, "teo", stack), **parameters)
        assert (right.interface, right.channel, right.sync_period) == ("socketcan", "can2", 0.02)
        with pytest.raises(ValueError, match="no CAN channel for part leftArm; give --channel leftArm=can3"):
            CanBackend.for_part(PartContext(teo.part("leftArm"), node, "teo", stack),
                                **{**parameters, "channel": {"rightArm": "can2"}})


@pytest.mark.parametrize("name", list(BACKENDS))
def test_each_back_end_s_factory_takes_exactly_its_declared_parameters(name: str) -> None:
    entry = BACKENDS[name]
    factory = inspect.signature(entry.load().for_part).parameters.values()
    assert {p.name for p in factory if p.kind is p.KEYWORD_ONLY} == {p.keyword for p in entry.parameters}
