"""shared.yamlfile: YAML read with its lines, checked by pydantic, problems as `path:line: field: message`."""
from __future__ import annotations

from pathlib import Path

import pytest
from pydantic import BaseModel, ConfigDict, Field, StrictBool, model_validator

from shared.yamlfile import YamlFileError, describe, locate, plain, problem, read_yaml, validate


class Joint(BaseModel):
    model_config = ConfigDict(extra="forbid")
    name: str
    limits: tuple[float, float]
    reverse: StrictBool = False
    tags: list[str] | str = []

    @model_validator(mode="after")
    def _ordered(self) -> "Joint":
        if not self.limits[0] < self.limits[1]:
            raise ValueError(f"limits must be [lower, upper] with lower < upper, got {list(self.limits)}")
        return self


class Arm(BaseModel):
    model_config = ConfigDict(extra="forbid")
    name: str
    period: float = Field(0.01, gt=0)
    joints: list[Joint]


class NotesError(YamlFileError):
    """What a caller defines: its own error class, raised with the problem lines."""


GOOD = """\
# an arm
name: left
period: 0.02
joints:
  - name: shoulder
    limits: [-90, 90]
  - {name: elbow, limits: [0, 120.5], reverse: true, tags: [a, b]}
"""


def _file(tmp_path: Path, text: str | bytes, name: str = "arm.yaml") -> Path:
    path = tmp_path / name
    path.write_bytes(text.encode() if isinstance(text, str) else text)
    return path


def test_a_good_file_validates_to_plain_values(tmp_path: Path) -> None:
    path = _file(tmp_path, GOOD)
    arm = validate(Arm, read_yaml(path), path)
    assert arm.period == 0.02 and [j.name for j in arm.joints] == ["shoulder", "elbow"]
    assert arm.joints[1].limits == (0.0, 120.5) and arm.joints[1].reverse is True
    tree = plain(read_yaml(_file(tmp_path, "a: &x true\nb: *x\nc: 0x1f\nd: 1_000\ne: 'q'\n")))
    assert tree == {"a": True, "b": True, "c": 31, "d": 1000, "e": "q"}
    assert [type(v) for v in tree.values()] == [bool, bool, int, int, str]


def test_every_problem_names_file_line_and_field_in_the_callers_error_class(tmp_path: Path) -> None:
    text = GOOD.replace("period: 0.02", "period: -1").replace("[-90, 90]", "[90, -90]") \
        .replace("reverse: true", "reverse: 1, colour: red")
    path = _file(tmp_path, text)
    with pytest.raises(NotesError) as caught:
        validate(Arm, read_yaml(path), path, NotesError)
    assert caught.value.problems == [
        f"{path}:3: period: Input should be greater than 0 (got -1)",
        f"{path}:5: joints[0]: limits must be [lower, upper] with lower < upper, got [90.0, -90.0]",
        f"{path}:7: joints[1].reverse: Input should be a valid boolean (got 1)",
        f"{path}:7: joints[1].colour: unknown field",
    ]
    assert str(caught.value) == "\n".join(caught.value.problems)


def test_missing_fields_point_at_the_mapping_that_lacks_them(tmp_path: Path) -> None:
    path = _file(tmp_path, "# nothing yet\n\nname: left\n")
    with pytest.raises(YamlFileError, match=rf"^{path}:3: joints: Field required$"):
        validate(Arm, read_yaml(path), path)
    path = _file(tmp_path, GOOD.replace("    limits: [-90, 90]\n", ""))
    with pytest.raises(YamlFileError, match=rf"^{path}:5: joints\[0\]\.limits: Field required$"):
        validate(Arm, read_yaml(path), path)
    path = _file(tmp_path, GOOD.replace("[0, 120.5]", "[0]"))
    with pytest.raises(YamlFileError, match=rf"^{path}:7: joints\[1\]\.limits\[1\]: Field required$"):
        validate(Arm, read_yaml(path), path)


def test_union_tags_are_not_fields_and_items_can_be_named_by_a_key(tmp_path: Path) -> None:
    path = _file(tmp_path, GOOD.replace("tags: [a, b]", "tags: [a, 3]"))
    tree = read_yaml(path)
    with pytest.raises(YamlFileError) as caught:             # tags: list[str] | str, both members fail
        validate(Arm, tree, path, item_key="name")
    assert caught.value.problems == [f"{path}:7: joints.elbow.tags[1]: Input should be a valid string (got 3)",
                                     f"{path}:7: joints.elbow.tags: Input should be a valid string"]
    loc = ("joints", 1, "tags", "list[str]", 1)             # as pydantic reports a union member
    assert locate(tree, loc) == (7, "joints[1].tags[1]")
    assert locate(tree, loc, item_key="name") == (7, "joints.elbow.tags[1]")
    assert locate(tree, ("joints", 0, "limits", 1), item_key="name") == (6, "joints.shoulder.limits[1]")
    assert locate(tree, ()) == (2, "(top level)")
    assert locate(None, ()) == (1, "(top level)")           # an empty file: its top
    assert problem(Path("a.yaml"), tree, ("joints", 9), "no such joint") == "a.yaml:4: joints[9]: no such joint"


def test_values_added_in_code_take_the_line_of_their_parent(tmp_path: Path) -> None:
    tree = read_yaml(_file(tmp_path, GOOD))
    tree["joints"][0]["reverse"] = "yes"                    # e.g. a default filled in before validation
    assert locate(tree, ("joints", 0, "reverse")) == (5, "joints[0].reverse")


@pytest.mark.parametrize(("content", "expected"), [
    ("name: left\njoints: [\n  - a\n", r"arm\.yaml:3: not valid YAML: expected the node content, but found '-'"),
    ("name: left\nname: right\n", r"arm\.yaml:2: not valid YAML: found duplicate key"),
    ("name: 'unterminated\n", r"arm\.yaml:2: not valid YAML: "),
    (b"name: left\nnote: caf\xe9\n", r"arm\.yaml:2: not UTF-8 text \(byte 20\)"),
])
def test_malformed_files_name_the_line(tmp_path: Path, content: str | bytes, expected: str) -> None:
    with pytest.raises(NotesError, match=expected):
        read_yaml(_file(tmp_path, content), NotesError)


def test_an_unreadable_file_is_named(tmp_path: Path) -> None:
    with pytest.raises(YamlFileError, match=rf"^{tmp_path / 'none.yaml'}: cannot read: No such file"):
        read_yaml(tmp_path / "none.yaml")
    with pytest.raises(YamlFileError, match=rf"^{tmp_path}: cannot read: Is a directory"):
        read_yaml(tmp_path)


def test_a_non_mapping_document_is_a_top_level_problem(tmp_path: Path) -> None:
    path = _file(tmp_path, "- just\n- a list\n")
    with pytest.raises(YamlFileError) as caught:
        validate(Arm, read_yaml(path), path)
    assert caught.value.problems == [f"{path}:1: (top level): Input should be a valid dictionary or instance of Arm"]


def test_describe_shows_the_offending_scalar_but_not_whole_mappings() -> None:
    assert describe({"type": "int_type", "loc": ("a",), "msg": "Input should be a valid integer",
                     "input": "x"}) == "Input should be a valid integer (got 'x')"
    assert describe({"type": "list_type", "loc": ("a",), "msg": "Input should be a valid list",
                     "input": {"k": 1}}) == "Input should be a valid list"
    assert describe({"type": "value_error", "loc": (), "msg": "Value error, too long", "input": 3}) == "too long"
