"""Demonstrations recorded in simulation: the scripted paths, then apps/record_demos.yaml end to end
(real DART simulator, camera, tracker, recorder, demonstrator) and `cgda learn` on what it left."""
from __future__ import annotations

import json
import subprocess
import uuid
import sys
from pathlib import Path

import numpy as np
import pytest
from ruamel.yaml import YAML

from modules.demonstrator.actions import ACTIONS, RATE, demonstration
from shared.bus import free_endpoint

ROOT = Path(__file__).resolve().parents[2]


def test_clean_is_one_turn_of_a_30_cm_circle_and_repetitions_differ_like_a_person_s() -> None:
    rng = np.random.default_rng(3)
    demos = [demonstration("clean", rng, duration=4.0) for _ in range(4)]
    for d in demos:
        p = d.paths["marker"]
        centre = (p.max(axis=0) + p.min(axis=0)) / 2
        diameter = 2 * np.linalg.norm(p[:, 1:] - centre[1:], axis=1).mean()
        assert abs(diameter - 0.30) < 0.02 and np.ptp(p[:, 0]) < 0.01       # a circle in the y–z plane
        assert np.linalg.norm(p[0] - p[-1]) < 0.03                          # one whole revolution
        speed = np.linalg.norm(np.diff(p, axis=0), axis=1) * RATE
        assert speed.max() < 2.0                                            # a hand, not a jump
    durations = [d.t[-1] for d in demos]
    assert np.ptp(durations) > 0.1 and all(3.0 < t < 5.1 for t in durations)
    bad = demonstration("clean", rng, bad=True, duration=4.0).paths["marker"]
    assert np.ptp(bad[:, 1]) < 0.2                                          # a wrong, smaller movement


@pytest.mark.parametrize("action", ACTIONS)
def test_every_action_gives_smooth_paths_for_scene_objects(action: str) -> None:
    d = demonstration(action, np.random.default_rng(0), duration=2.0)
    assert set(d.paths) <= {"marker", "red", "green"} and len(d.t) > 50
    for p in d.paths.values():
        assert p.shape == (len(d.t), 3) and np.isfinite(p).all()
        assert np.abs(np.diff(p, axis=0)).max() < 0.05
    if action == "blocks":
        assert np.ptp(d.paths["red"], axis=0).max() == 0                    # the red block is left alone
        gap = np.linalg.norm(d.paths["red"] - d.paths["green"], axis=1)
        assert gap[-1] < gap[0] - 0.1                                       # green is brought to it


@pytest.mark.timeout(90)
def test_record_demos_app_end_to_end_then_cgda_learn(tmp_path: Path) -> None:
    yaml = YAML()
    app = yaml.load((ROOT / "apps" / "record_demos.yaml").read_text())
    mods = {m["id"]: m for m in app["modules"]}
    mods["recorder"]["parameters"]["dir"] = str(tmp_path / "demos")
    mods["demonstrator"]["parameters"].update(count=3, duration=2.0, bad=1)
    with (tmp_path / "app.yaml").open("w") as f:
        yaml.dump(app, f)
    cgda = [sys.executable, "-c", "from shared.cli import main; main()"]
    run = subprocess.run([*cgda, "run", str(tmp_path / "app.yaml"), "--listen", free_endpoint(),
                          "--namespace", f"rec{uuid.uuid4().hex[:8]}", "--run-dir", str(tmp_path / "run")],
                         cwd=ROOT, capture_output=True, text=True, timeout=80)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-2000:]
    files = sorted((tmp_path / "demos" / "clean").glob("*/tracker/marker/features/data.log"))
    assert [f.parts[-5] for f in files] == ["001", "002", "003"]
    for f in files:
        rows = np.loadtxt(f)
        assert rows.shape[1] == 5 and len(rows) > 30                      # id, stamp, x y z at the camera's rate
        xyz = rows[:, 2:]
        assert abs(xyz[:, 0].mean() - 600) < 40 and abs(xyz[:, 2].mean() - 450) < 40   # in front of TEO, mm
    good = np.loadtxt(files[0])[:, 2:]
    assert np.ptp(good[:, 1]) > 250 and np.ptp(good[:, 2]) > 250          # the 30 cm circle, seen in mm
    learn = subprocess.run([*cgda, "learn", *map(str, files), "--name", "clean", "--library",
                            str(tmp_path / "lib"), "--json"], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert learn.returncode == 0, learn.stderr
    model = json.loads(learn.stdout)
    scored = [f["name"] for f in model["provenance"]["feature_scores"]]
    assert scored and set(scored) <= {"x", "y", "z"}                   # named by the info.log, not col0…
    assert model["features"] and all(f["name"] in scored and f["unit"] == "mm" for f in model["features"])
    assert (tmp_path / "lib" / "clean.json").is_file()
    assert [d["name"] for d in model["provenance"]["discarded_demonstrations"]] == [str(files[2])]
