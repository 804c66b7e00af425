"""The back ends by name, each with the parameters it takes: what `--backend` offers.

Like python-can's interface table, an entry names its class as "package.module:Class", imported
only when that back end is used (so `--backend sim` never loads canopen or python-can). Its
parameters are declared in the entry, beside that string, rather than on the class: the
controller manager's flags (one group per back end in `--help`) and their validation are built
from them without importing any back end. A back end of another package plugs in with one
`register_backend(...)` call; its class builds itself per part with `Backend.for_part`, which
receives the validated parameters as keywords.
"""
from __future__ import annotations

import argparse
import importlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from modules.controller_manager.backends.base import Backend
from shared.robot.model import Joint

_TAKES = {str: ((str,), "a string"), int: ((str, int), "an integer"),
          float: ((str, int, float), "a number"), bool: ((bool,), "true or false (a switch)")}
"""Per parameter type: the values accepted for conversion (flag text or YAML) and their name."""


@dataclass(frozen=True)
class Parameter:
    """One setting of a back end: the flag `--<name>` and the keyword `<name_with_underscores>` of
    its `for_part`. `type` is str, int, float, bool (a switch) or dict (KEY=VALUE words)."""
    name: str
    type: type
    default: Any
    help: str
    metavar: str | None = None

    @property
    def keyword(self) -> str:
        return self.name.replace("-", "_")

    def convert(self, value: object) -> Any:
        """`value` (a flag's text, or a value from YAML) as this parameter's type; ValueError if not."""
        if self.type is dict:
            if isinstance(value, list | tuple):
                pairs = [str(word).partition("=") for word in value]
                if all(key and val for key, _, val in pairs):
                    return {key: val for key, _, val in pairs}
            raise ValueError(f"takes {self.metavar or 'KEY=VALUE'} words, got {value!r}")
        accepted, kind = _TAKES[self.type]
        if type(value) in accepted:          # exact types: True is no number here
            try:
                return self.type(value)
            except ValueError:
                pass
        raise ValueError(f"takes {kind}, got {value!r}")


@dataclass(frozen=True)
class BackendEntry:
    """A registered back end: its name, its class as "package.module:Class", what it drives and
    the parameters it takes."""
    name: str
    target: str
    help: str
    parameters: tuple[Parameter, ...] = ()

    def load(self) -> type[Backend]:
        """The back end's class, importing its module (and whatever stack it needs) now."""
        module, cls = self.target.split(":")
        return getattr(importlib.import_module(module), cls)

    def validate(self, given: Mapping[str, object]) -> dict[str, Any]:
        """Keywords for `for_part` from `given` ({parameter name: value}), defaults filled in.
        ValueError naming the back end, each wrong parameter and its value, all at once."""
        own = {p.name: p for p in self.parameters}
        problems = []
        for name in sorted(given.keys() - own.keys()):
            owners = [e.name for e in BACKENDS.values() if name in {p.name for p in e.parameters}]
            whose = f"a parameter of --backend {', '.join(owners)}" if owners else "no back end's parameter"
            takes = ", ".join(f"--{p}" for p in own) or "no parameters"
            problems.append(f"--backend {self.name} takes no --{name} ({whose}; {self.name} takes {takes})")
        values = {}
        for p in self.parameters:
            try:
                values[p.keyword] = p.convert(given[p.name]) if p.name in given else p.default
            except ValueError as exc:
                problems.append(f"--backend {self.name}: --{p.name} {exc}")
        if problems:
            raise ValueError("; ".join(problems))
        return values


BACKENDS: dict[str, BackendEntry] = {}
"""Every back end by name, in registration order."""


def register_backend(name: str, target: str, help: str, *parameters: Parameter) -> None:
    """Offer `target` ("package.module:Class", a `Backend`) as `--backend name` with `parameters`."""
    BACKENDS[name] = BackendEntry(name, target, help, parameters)


def add_backend_arguments(parser: argparse.ArgumentParser, default: str = "sim") -> None:
    """`--backend` and a group with the flags of each registered back end."""
    parser.add_argument("--backend", choices=list(BACKENDS), default=default,
                        help="hardware behind the boards; its parameters are in its group below")
    for entry in BACKENDS.values():
        group = parser.add_argument_group(f"--backend {entry.name}", entry.help)
        for p in entry.parameters:
            shown = "" if p.default in (None, False, {}) else f" (default: {p.default})"
            if p.type is bool:        # default None throughout: validation tells given from not given
                group.add_argument(f"--{p.name}", action="store_true", default=None, help=p.help + shown)
            else:
                group.add_argument(f"--{p.name}", nargs="*" if p.type is dict else None, metavar=p.metavar,
                                   help=p.help + shown)


def backend_from(args: argparse.Namespace) -> tuple[BackendEntry, dict[str, Any]]:
    """The back end `--backend` names and its validated `for_part` keywords (see `validate`)."""
    given = {p.name: getattr(args, p.keyword) for e in BACKENDS.values() for p in e.parameters
             if getattr(args, p.keyword) is not None}
    entry = BACKENDS[args.backend]
    return entry, entry.validate(given)


def make_backend(kind: str, joints: Sequence[Joint], **cfg: Any) -> Backend:
    """A back end of `kind` for `joints`, built with its class's own keywords `cfg`."""
    if kind not in BACKENDS:
        raise ValueError(f"unknown back end {kind!r}; known: {', '.join(BACKENDS)}")
    return BACKENDS[kind].load()(joints, **cfg)


register_backend(
    "sim", "modules.controller_manager.backends.sim:SimBackend",
    "the simulator's hardware keys <hw-prefix>/hw/<part>/state|setpoint",
    Parameter("hw-prefix", str, None, "prefix of the simulator's hardware keys (default: --prefix)"),
)
register_backend(
    "can", "modules.controller_manager.backends.can:CanBackend",
    "CiA 402 Technosoft iPOS drives over python-can + canopen, one bus per part",
    Parameter("interface", str, "socketcan", "python-can interface (socketcan, pcan, virtual, zenoh: the bus "
                                             "of `python -m modules.can_drives`, …)"),
    Parameter("channel", dict, {}, "CAN channel per part (TEO: leftArm=can3 rightArm=can2; zenoh: the key "
                                   "<prefix>/can/<channel>)", metavar="PART=CHANNEL"),
    Parameter("bitrate", int, 1_000_000, "CAN bit rate (bit/s)"),
    Parameter("sync-period", float, 0.02, "CAN SYNC period (s)"),
    Parameter("emulate", bool, False, "emulated iPOS drives on an in-process virtual bus per part "
                                      "(overrides --interface and --channel)"),
)
