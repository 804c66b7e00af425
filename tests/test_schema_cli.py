"""`cgda schema list | show`: every schema on the wire, with fields, types and units."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def cgda(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "modules.cli", *args], cwd=ROOT, capture_output=True, text=True,
                          timeout=60)


def test_schema_show_prints_fields_types_units_and_defaults() -> None:
    r = cgda("schema", "show", "cgda.JointState")
    assert r.returncode == 0, r.stderr
    lines = [line.split() for line in r.stdout.splitlines()]
    assert r.stdout.startswith("cgda.JointState/1: ")
    assert ["position", "array", "deg"] in lines
    assert ["velocity", "array", "deg/s", "[]"] in lines
    assert ["mode", "list[pos|vel|posd|torq|idl]", "[]"] in lines
    assert cgda("schema", "show", "cgda.RolloutRequest/1").stdout.count("\n") == 8    # title, header, 6 fields


def test_schema_list_names_every_contract_and_an_unknown_schema_fails() -> None:
    listed = {line.split()[0] for line in cgda("schema", "list").stdout.splitlines()}
    assert {"cgda.JointState/1", "cgda.JointCommand/1", "cgda.Image/1", "cgda.Features/1", "cgda.SceneState/1",
            "cgda.RolloutRequest/1", "cgda.RolloutReply/1", "cgda.PlannerProgress/1", "cgda.RpcRequest/1"} <= listed
    r = cgda("schema", "show", "cgda.Nothing")
    assert r.returncode == 1 and "no schema 'cgda.Nothing'" in r.stderr
