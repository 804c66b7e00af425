"""Launch arguments: `MODULE.PARAM=VALUE` overrides of the module parameters in an app document.

`cgda run APP.yaml planner.seed=3` (the supervisor) and `cgda thesis` (which sizes each experiment's
app) apply them by this one rule, to the round-trip tree of the app file before it is checked, so
what is checked, run and copied into the run folder is one document. It lives in shared/ because
modules do not import each other.
"""
from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ruamel.yaml import YAML, YAMLError

from shared.yamlfile import YamlFileError

SET_OPTIONS = "set"
"""The parameter holding `NAME=VALUE` option entries (the planner's); overrides set its entries."""
Overrides = dict[str, dict[str, Any]]
"""module id → {parameter: value}, from `MODULE.PARAM=VALUE` launch arguments; None removes."""


def parse_overrides(args: Sequence[str], error: type[YamlFileError] = YamlFileError) -> Overrides:
    """`MODULE.PARAM=VALUE` launch arguments → {module: {param: value}}, VALUE read as YAML (so `3`,
    `[0, 1]`, `true` are typed) and an empty VALUE (or `null`) meaning "remove"; the last of a
    repeated MODULE.PARAM wins, as with `ros2 launch … name:=value`."""
    out: Overrides = {}
    problems = []
    for arg in args:
        target, sep, text = arg.partition("=")
        module_id, dot, name = target.partition(".")
        if not (sep and dot and module_id and name):
            problems.append(f"command line: {arg!r}: expected MODULE.PARAM=VALUE, e.g. planner.seed=3")
            continue
        try:
            value = YAML(typ="safe").load(text)
            json.dumps(value)               # what an app file holds: no dates, sets or other YAML types
        except YAMLError as exc:
            problems.append(f"command line: {arg!r}: VALUE is not YAML: {getattr(exc, 'problem', None) or exc}")
            continue
        except TypeError:
            problems.append(f"command line: {arg!r}: VALUE is a {type(value).__name__}; give a number, string, "
                            f"boolean, list or mapping (quote it to keep it a string)")
            continue
        out.setdefault(module_id, {})[name] = value
    if problems:
        raise error(problems)
    return out


def apply_overrides(tree: Any, overrides: Overrides, source: str,
                    error: type[YamlFileError] = YamlFileError) -> None:
    """Sets module parameters in an app tree (before it is checked), in place. For each PARAM of a
    module: a key of its `parameters` is replaced; else an entry `PARAM=…` of its `set:` list (the
    planner's execute options: seed, epsilon, optimizer, …) is replaced; else PARAM is added as a
    parameter (`--PARAM VALUE`). A value of None removes the key or entry. Raises `error` naming
    `source`, the module and the parameter."""
    modules = {m.get("id"): m for m in tree.get("modules") or [] if isinstance(m, dict)}
    problems = []
    for module_id, params in overrides.items():
        module = modules.get(module_id)
        if module is None:
            problems.append(f"{source}: no module {module_id!r} to set {', '.join(params)} on; "
                            f"modules: {', '.join(str(m) for m in modules)}")
            continue
        parameters = module.setdefault("parameters", {})
        if not isinstance(parameters, dict):
            problems.append(f"{source}: {module_id}.{next(iter(params))}: the parameters of {module_id!r} are "
                            f"literal arguments, not named ones, so none can be set by name")
            continue
        for name, value in params.items():
            _set_parameter(parameters, name, value)
    if problems:
        raise error(problems)


def _set_parameter(parameters: dict[str, Any], name: str, value: Any) -> None:
    entries = parameters.get(SET_OPTIONS)
    hit = None
    if name not in parameters and isinstance(entries, list):
        hit = next((i for i, e in enumerate(entries) if isinstance(e, str) and e.partition("=")[0] == name), None)
    if hit is not None:
        if value is None:
            del entries[hit]
        else:       # the planner reads the text after `=` as JSON, else as a bare word
            entries[hit] = f"{name}={value if isinstance(value, str) else json.dumps(value)}"
    elif value is None:
        parameters.pop(name, None)
    else:
        parameters[name] = value


def write_document(tree: Any, out: Path) -> Path:
    """Writes a round-trip tree (comments kept) as YAML to `out`."""
    out.parent.mkdir(parents=True, exist_ok=True)
    with out.open("w", encoding="utf-8") as f:
        YAML(typ="rt").dump(tree, f)
    return out
