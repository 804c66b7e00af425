"""App files: which modules an experiment runs, how they are wired, started, watched and stopped.

An app file is YAML checked against the pydantic models below *before anything starts*: every
problem is reported at once, each naming the file, the line and the field
(`apps/x.yaml:12: modules.sim.restart: ...`), so a typo never becomes a half-started system.
"""
from __future__ import annotations

import functools
import graphlib
import importlib.util
import re
import shutil
import signal
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import AfterValidator, BaseModel, ConfigDict, Field, NonNegativeInt, PositiveFloat, model_validator
from pydantic_core import ErrorDetails

from shared.bus import validate_chunk, validate_key
from shared.bus.settings import DEFAULT_ROUTER
from shared.contracts.supervisor import SUPERVISOR_NAME, GiveUp
from shared.launch import Overrides, apply_overrides
from shared.yamlfile import YamlFileError, describe, problem, read_yaml, validate

RESERVED_PARAMETERS = {"name": "the module id is its name",
                       "prefix": "use the module's `prefix` field",
                       "connect": "the supervisor connects every module to its router",
                       "listen": "the supervisor sets it", "namespace": "set it in `zenoh.namespace`"}
CLEAN_SIGNALS = frozenset({signal.SIGHUP, signal.SIGINT, signal.SIGTERM, signal.SIGPIPE})
"""Signals that ask a process to end (systemd's clean ones): `on-abnormal` does not restart after them."""
_ENDPOINT = re.compile(r"^[a-z][a-z0-9-]*/\S+:(\d+)$")
_ENV_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_RUST_WHERE = re.compile(r" at \S+\.rs:\d+\.?")   # zenoh's source location in its messages
_PACKAGE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*$")
BACKOFF_MAX = 30.0
"""Longest restart delay (s); a module that ran longer than this before failing starts the ladder again."""
ID = "id"
"""Modules are named by their id in field paths: `modules.sim.restart`, not `modules[2].restart`."""


def _chunk(what: str) -> AfterValidator:
    return AfterValidator(lambda v: validate_chunk(v, what))


def _key(value: str) -> str:
    return validate_key(value, "key expression")


def _namespace(value: str) -> str:
    if "*" in validate_key(value, "namespace") or value.startswith("@"):
        raise ValueError(f"invalid namespace {value!r}: no wildcards or '@'")
    return value


def _router_endpoint(value: str) -> str:
    match = _ENDPOINT.match(value)
    if not match:
        raise ValueError(f"invalid endpoint {value!r}: expected e.g. {DEFAULT_ROUTER}")
    if int(match.group(1)) == 0:
        raise ValueError(f"endpoint {value!r}: modules need a known port to connect to, not 0")
    return value


def _env_name(value: str) -> str:
    if not _ENV_NAME.match(value):
        raise ValueError(f"invalid environment variable name {value!r}")
    return value


def _package(value: str) -> str:
    if not _PACKAGE.match(value):
        raise ValueError(f"invalid package name {value!r}: a package under modules/, e.g. dart_sim")
    return value


ModuleId = Annotated[str, _chunk("module id")]
HostId = Annotated[str, _chunk("host name")]
Prefix = Annotated[str, _chunk("prefix")]
KeyExpr = Annotated[str, AfterValidator(_key)]
Scalar = str | int | float | bool


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, frozen=True)


class Ready(_Strict):
    """When a module counts as started: its presence token, a sample on each key, an answer on each
    queryable — all of them, within `timeout` seconds."""
    presence: bool = Field(True, description="wait for the token @alive/<id>")
    keys: list[KeyExpr] = Field(default_factory=list, description="wait for a sample on each key")
    queryables: list[KeyExpr] = Field(default_factory=list, description="wait for an answer on each key")
    timeout: PositiveFloat = Field(10.0, description="seconds before the start fails")


class ModuleSpec(_Strict):
    """One process of the app: a project module (`module: dart_sim`) or any `command`."""
    id: ModuleId = Field(description="unique; also the module's --name and presence token")
    module: Annotated[str, AfterValidator(_package)] | None = Field(
        None, description="package under modules/, run as `python -m modules.<module> --name <id>`")
    command: list[str | int | float] | None = Field(
        None, min_length=1, description="any program; a leading `python` is the supervisor's interpreter")
    parameters: dict[str, Scalar | list[Scalar]] | list[str] = Field(
        default_factory=dict, description="{flag: value} → --flag value (true → --flag), or literal arguments")
    prefix: Prefix | None = Field(None, description="key prefix (CGDA_PREFIX); the app's prefix by default")
    needs: list[ModuleId] = Field(default_factory=list, description="ids started and ready before this one")
    spawn: Literal["ready", "early"] = Field("ready", description=(
        "ready: spawned once every module of `needs` is ready; early: spawned with the app, imports "
        "while its needs start and runs once they are ready (a `module` only; see modules/supervisor/gate.py)"))
    ready: Ready = Field(default_factory=Ready)
    restart: Literal["never", "on-failure", "on-abnormal", "always"] = Field("never", description=(
        "when an exit is restarted: on-failure on a non-zero code or a signal; on-abnormal on a signal only "
        "(SIGKILL, SIGSEGV; not SIGINT, SIGTERM, SIGHUP, SIGPIPE), so a job's own exit code is its result"))
    max_restarts: NonNegativeInt = Field(5, description="restarts allowed within `restart_window` (systemd's "
                                                       "StartLimitBurst); one more failure gives up")
    restart_window: PositiveFloat = Field(60.0, description=(
        "seconds of the sliding window `max_restarts` counts in (systemd's StartLimitIntervalSec): failures "
        "spaced wider than this never spend the budget"))
    backoff: PositiveFloat = Field(0.1, description="first restart delay (s), doubled on each quick failure "
                                   "(systemd's RestartSec default)")
    on_give_up: GiveUp = Field("stop-app", description=(
        "when the budget is spent: stop-app ends the app with a non-zero code; mark-failed leaves the module "
        "failed (logged, in `status`, its dependents marked) and the app goes on"))
    env: dict[Annotated[str, AfterValidator(_env_name)], Scalar] = Field(default_factory=dict)
    stop_timeout: PositiveFloat = Field(5.0, description="seconds allowed to each of SIGINT and SIGTERM")
    host: HostId | None = Field(None, description="a host of `hosts`: started there by its agent; default this one")

    @model_validator(mode="after")
    def _one_program(self) -> "ModuleSpec":
        if (self.module is None) == (self.command is None):
            raise ValueError("give exactly one of `module` (a package under modules/) or `command`")
        if self.spawn == "early" and self.module is None:
            raise ValueError("spawn: early is for a `module` (its imports run while it waits); not a `command`")
        return self

    def backoff_delays(self) -> list[float]:
        """The delays before restarts 1..max_restarts when each run fails at once: the ladder the
        supervisor climbs (doubling from `backoff`, at most BACKOFF_MAX)."""
        return [min(self.backoff * 2 ** k, BACKOFF_MAX) for k in range(self.max_restarts)]

    def wants_restart(self, returncode: int) -> bool:
        """Whether `restart` asks for a restart after an exit with `returncode` (-N: signal N)."""
        if self.restart == "on-abnormal":
            return returncode < 0 and -returncode not in CLEAN_SIGNALS
        return self.restart == "always" or (self.restart == "on-failure" and returncode != 0)

    def argv(self, python: str = sys.executable) -> list[str]:
        """The command line this module is started with; `python` stands for the interpreter
        (an agent on another host runs its own)."""
        if self.module is not None:
            run = ["modules.supervisor.gate", self.module] if self.spawn == "early" else [f"modules.{self.module}"]
            head = [python, "-m", *run, "--name", self.id]
        else:
            assert self.command is not None
            program, *args = (str(word) for word in self.command)
            head = [python if program in ("python", "python3") else program, *args]
        return head + parameter_args(self.parameters)


class ZenohSpec(_Strict):
    listen: Annotated[str, AfterValidator(_router_endpoint)] = Field(
        DEFAULT_ROUTER, description="the supervisor's router endpoint; every module connects to it")
    namespace: Annotated[str, AfterValidator(_namespace)] | None = Field(
        None, description="Zenoh namespace isolating this app from others on the same network")
    config: Annotated[Path, Field(strict=False)] | None = Field(None, description="Zenoh config file (TLS, user/password, ACL), "
                                                  "relative to the app file")


class HostSpec(_Strict):
    """A host whose agent (`cgda agent --host NAME`) starts the modules placed on it."""
    description: str = ""
    timeout: PositiveFloat = Field(10.0, description="seconds to wait for the agent when a module there starts")


class App(_Strict):
    """An experiment: its modules, how they depend on each other, and the bus they share."""
    name: Prefix
    description: str = ""
    prefix: Prefix = Field("teoSim", description="default key prefix of every module")
    zenoh: ZenohSpec = Field(default_factory=ZenohSpec)
    hosts: dict[HostId, HostSpec] = Field(default_factory=dict, description="other hosts, for modules' `host`")
    modules: list[ModuleSpec] = Field(min_length=1)
    main: ModuleId | None = Field(None, description="the module whose exit ends the app, with its exit code")

    def module(self, module_id: str) -> ModuleSpec:
        return next(m for m in self.modules if m.id == module_id)

    def start_batches(self) -> list[list[ModuleSpec]]:
        """Modules in dependency order: each batch needs only earlier ones; file order within a batch."""
        order = {m.id: i for i, m in enumerate(self.modules)}
        sorter = graphlib.TopologicalSorter({m.id: m.needs for m in self.modules})
        sorter.prepare()
        batches = []
        while sorter.is_active():
            ready = sorted(sorter.get_ready(), key=order.__getitem__)
            batches.append([self.module(i) for i in ready])
            sorter.done(*ready)
        return batches


def parameter_args(parameters: dict[str, Any] | list[str]) -> list[str]:
    if isinstance(parameters, list):
        return list(parameters)
    args: list[str] = []
    for flag, value in parameters.items():
        values = value if isinstance(value, list) else [value]
        if values == [False]:
            continue
        args.append(f"--{flag}")
        args.extend(str(v) for v in values if v is not True)
    return args


class AppError(YamlFileError):
    """An app file that cannot run; `problems` are `file:line: field: message` lines."""


Where = Callable[[tuple[Any, ...], str], str]
"""`where(loc, message)`: a problem line for the field at `loc` of the app file."""


def schema() -> dict[str, Any]:
    """The JSON schema of app files, for editors and for `cgda run --schema`."""
    return App.model_json_schema()


def load_app(path: Path, overrides: Overrides | None = None) -> App:
    """Reads and checks an app file (with `overrides` applied); raises AppError listing every problem."""
    return check_app(read_app(path, overrides), path)


def read_app(path: Path, overrides: Overrides | None = None, source: str | None = None) -> Any:
    """The app file's round-trip tree with `overrides` (given in `source`, default the file) applied:
    what is checked, run and copied into the run folder (comments kept), so the copy is what ran."""
    tree = read_yaml(path, AppError)
    if not isinstance(tree, dict):
        raise AppError([f"{path}:1: an app file is a mapping (name, modules, ...), not {type(tree).__name__}"])
    if overrides:
        apply_overrides(tree, overrides, source or str(path), AppError)
    return tree


def check_app(tree: Any, path: Path) -> App:
    """An app tree (from `read_app`) checked; problems name `path`, the line and the field."""
    app = validate(App, tree, path, AppError, item_key=ID, message=_message)
    where: Where = functools.partial(problem, path, tree, item_key=ID)
    problems = _check_graph(app, where) + _check_programs(app, where) + _check_restarts(app, where)
    if app.zenoh.config is not None:
        config = app.zenoh.config if app.zenoh.config.is_absolute() else path.parent / app.zenoh.config
        if not config.is_file():
            problems.append(where(("zenoh", "config"), f"no Zenoh config file {config}"))
        app = app.model_copy(update={"zenoh": app.zenoh.model_copy(update={"config": config.resolve()})})
    if problems:
        raise AppError(problems)
    return app


def _check_graph(app: App, where: Where) -> list[str]:
    problems, seen = [], set()
    ids = {m.id for m in app.modules}
    for i, m in enumerate(app.modules):
        if m.id in seen or m.id == SUPERVISOR_NAME:
            why = "is the supervisor's own name" if m.id == SUPERVISOR_NAME else "is used twice"
            problems.append(where(("modules", i, "id"), f"module id {m.id!r} {why}"))
        seen.add(m.id)
        if m.host is not None and m.host not in app.hosts:
            known = f"hosts: {', '.join(sorted(app.hosts))}" if app.hosts else "the app file has no `hosts`"
            problems.append(where(("modules", i, "host"), f"unknown host {m.host!r} ({known})"))
        for j, need in enumerate(m.needs):
            if need not in ids:
                problems.append(where(("modules", i, "needs", j), f"unknown module {need!r} (modules: {', '.join(sorted(ids))})"))
    if app.main is not None and app.main not in ids:
        problems.append(where(("main",), f"unknown module {app.main!r}"))
    if not problems:
        try:
            graphlib.TopologicalSorter({m.id: m.needs for m in app.modules}).prepare()
        except graphlib.CycleError as exc:
            cycle = exc.args[1][::-1]      # graphlib lists dependencies first; we say who needs whom
            first = [m.id for m in app.modules].index(cycle[0])
            problems.append(where(("modules", first, "needs"), f"dependency cycle: {' needs '.join(cycle)}"))
    return problems


def _check_restarts(app: App, where: Where) -> list[str]:
    """A budget the backoff alone can never spend is refused: if the delays between the first and the
    last of `max_restarts` restarts span the window, the oldest restart has left it before the last
    failure, so the module would be restarted for ever (as systemd's StartLimitBurst with a long RestartSec)."""
    problems = []
    for i, m in enumerate(app.modules):
        span = sum(m.backoff_delays()[1:])
        if m.restart != "never" and span >= m.restart_window:
            problems.append(where(("modules", i, "restart_window"), (
                f"{m.restart_window:g} s cannot hold {m.max_restarts} restarts whose backoff alone spaces them over "
                f"{span:g} s: the budget would never be spent; widen restart_window or lower max_restarts/backoff")))
    return problems


def _check_programs(app: App, where: Where) -> list[str]:
    problems = []
    root = Path(importlib.util.find_spec("modules").origin).parent
    for i, m in enumerate(app.modules):
        if m.module is not None and not (root.joinpath(*m.module.split(".")) / "__main__.py").is_file():
            problems.append(where(("modules", i, "module"),
                                  f"no module package modules/{m.module.replace('.', '/')} with a __main__.py"))
        if m.command is not None and m.host is None and str(m.command[0]) not in ("python", "python3") and \
                shutil.which(str(m.command[0])) is None:      # another host's PATH is its agent's to check
            problems.append(where(("modules", i, "command"), f"program {m.command[0]!r} not found on PATH"))
        if m.module is not None and isinstance(m.parameters, dict):
            for flag in m.parameters.keys() & RESERVED_PARAMETERS.keys():
                problems.append(where(("modules", i, "parameters", flag),
                                      f"--{flag} is not a parameter: {RESERVED_PARAMETERS[flag]}"))
    return problems


def _message(err: ErrorDetails) -> str:
    return _RUST_WHERE.sub("", describe(err))
