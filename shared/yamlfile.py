"""YAML files checked by pydantic models, with errors that name the file, the line and the field.

Robot descriptions, tracker configs, scenes and app files are all read the same way: ruamel's
round-trip loader keeps the position of every node, the plain values go to a pydantic model,
and each problem becomes one `path:line: field: message` line that an editor can jump to.

    tree = read_yaml(path, RobotFileError)
    spec = validate(RobotSpec, tree, path, RobotFileError)

Checks made after validation (a module id used twice, a file that does not exist) report the
same way with `problem(path, tree, loc, message)`.
"""
from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, NamedTuple, TypeVar

from pydantic import BaseModel, ConfigDict, ValidationError
from pydantic_core import ErrorDetails
from ruamel.yaml import YAML
from ruamel.yaml.error import MarkedYAMLError, YAMLError
from ruamel.yaml.scalarbool import ScalarBoolean

__all__ = ["YamlFileError", "Location", "read_yaml", "locate", "problem", "describe", "plain", "validate"]

Model = TypeVar("Model", bound=BaseModel)
Loc = Sequence[int | str]


class Spec(BaseModel):
    """The base of every model read from a file: an unknown field is an error, values are frozen."""
    model_config = ConfigDict(extra="forbid", frozen=True)


class YamlFileError(ValueError):
    """A YAML file that cannot be used; `problems` holds one `path:line: field: message` line each."""

    def __init__(self, problems: str | Sequence[str]) -> None:
        self.problems = [problems] if isinstance(problems, str) else list(problems)
        super().__init__("\n".join(self.problems))


def read_yaml(path: Path, error: type[YamlFileError] = YamlFileError) -> Any:
    """The round-trip tree of a YAML file (None for an empty one).

    A file that cannot be read, is not UTF-8 or is not valid YAML raises `error` naming the
    file and, where there is one, the line.
    """
    try:
        text = path.read_bytes().decode("utf-8")
    except OSError as exc:
        raise error(f"{path}: cannot read: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        line = exc.object[: exc.start].count(b"\n") + 1
        raise error(f"{path}:{line}: not UTF-8 text (byte {exc.start})") from None
    try:
        return YAML(typ="rt").load(text)
    except MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = f"{path}:{mark.line + 1}" if mark else str(path)
        raise error(f"{where}: not valid YAML: {exc.problem or exc.context}") from None
    except YAMLError as exc:
        raise error(f"{path}: not valid YAML: {exc}") from None


class Location(NamedTuple):
    """Where an error location points: a 1-based line and a field path such as `modules.sim.restart`."""

    line: int
    field: str


def _line_in(node: Any, part: int | str, line: int) -> int:
    """The 0-based line ruamel kept for `node[part]`; `line` when it kept none (a value added in code)."""
    try:
        return (node.lc.key(part) if isinstance(node, dict) else node.lc.item(part))[0]
    except (AttributeError, KeyError, IndexError, TypeError):
        return line


def locate(tree: Any, loc: Loc, item_key: str | None = None) -> Location:
    """The line and field path of a pydantic error location in a round-trip tree.

    The line is that of the deepest node along `loc` that is in the file: a missing field gives
    the line of the mapping that lacks it, and the top of the file when nothing matches.
    pydantic's union tags (`list[str]`, `str`, `function-after[...]`) are not fields and are left out.
    Sequence items are `[i]`, or with `item_key` the value of that key when the item has it
    (`modules.sim` rather than `modules[0]`), which stays right when items are reordered.
    """
    node = tree
    line = getattr(getattr(tree, "lc", None), "line", None) or 0
    field = ""
    for part in loc:
        present = isinstance(node, dict) and part in node
        if isinstance(part, str) and not present and ("[" in part or not isinstance(node, dict)):
            continue
        if isinstance(node, list) and isinstance(part, int) and 0 <= part < len(node):
            line, node = _line_in(node, part, line), node[part]
            ident = node.get(item_key) if item_key is not None and isinstance(node, dict) else None
            field += f".{ident}" if isinstance(ident, str) else f"[{part}]"
            continue
        field += f"[{part}]" if isinstance(part, int) else f".{part}" if field else str(part)
        if present:
            line, node = _line_in(node, part, line), node[part]
        else:
            node = None
    return Location(line + 1, field or "(top level)")


def problem(path: Path, tree: Any, loc: Loc, message: str, item_key: str | None = None) -> str:
    """One report line, `path:line: field: message`, for `loc` in the tree read from `path`."""
    line, field = locate(tree, loc, item_key)
    return f"{path}:{line}: {field}: {message}"


def describe(err: ErrorDetails) -> str:
    """pydantic's message as the person editing the file needs it: the offending value is shown
    unless it is a whole mapping or list, and a validator's own message stands as it is."""
    if err["type"] == "extra_forbidden":
        return "unknown field"
    if err["type"] == "value_error":
        return err["msg"].removeprefix("Value error, ")
    if err["type"] == "missing" or isinstance(err.get("input"), (dict, list)):
        return err["msg"]
    return f"{err['msg']} (got {err.get('input')!r})"


def plain(node: Any) -> Any:
    """ruamel's round-trip types as plain Python, so strict validation sees ordinary values."""
    if isinstance(node, dict):
        return {plain(k): plain(v) for k, v in node.items()}
    if isinstance(node, list):
        return [plain(v) for v in node]
    if isinstance(node, (bool, ScalarBoolean)):
        return bool(node)
    for kind in (int, float, str):
        if isinstance(node, kind):
            return kind(node)
    return node


def validate(model: type[Model], tree: Any, path: Path, error: type[YamlFileError] = YamlFileError, *,
             item_key: str | None = None, message: Callable[[ErrorDetails], str] = describe) -> Model:
    """The tree checked against `model`; raises `error` with one `problem` line per pydantic error.

    `item_key` names sequence items (see `locate`); `message` turns an error into its text.
    """
    try:
        return model.model_validate(plain(tree))
    except ValidationError as exc:
        raise error([problem(path, tree, err["loc"], message(err), item_key)
                     for err in exc.errors(include_url=False)]) from None
