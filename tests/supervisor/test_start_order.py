"""The start is event-driven: a module is spawned once the modules it needs are ready, not when the
whole tier before it is; a `spawn: early` module is spawned at once and runs once they are ready."""
from __future__ import annotations

from pathlib import Path

import pytest

from modules.supervisor.app import AppError, load_app

pytestmark = pytest.mark.timeout(40)


def test_a_module_starts_once_its_own_needs_are_ready_not_its_tier(supervise, counter) -> None:
    run = supervise(f"""
modules:
  - id: slow
    command: {counter('slow', '--configure-delay', '4')}
  - id: fast
    command: {counter('fast')}
  - id: after_fast
    command: {counter('after_fast')}
    needs: [fast]
  - id: last
    command: {counter('last')}
    needs: [slow, after_fast]
""")
    run.wait_for("all 4 modules ready")
    assert run.index("fast ready") < run.index("started after_fast") < run.index("slow ready")
    assert run.index("after_fast ready") < run.index("slow ready") < run.index("started last")



def test_an_early_module_is_spawned_at_once_and_runs_once_its_needs_are_ready(supervise, counter) -> None:
    run = supervise(f"""
modules:
  - id: base
    command: {counter('base', '--configure-delay', '1.5')}
  - id: monitor
    module: joint_monitor
    spawn: early
    needs: [base]
""")
    run.wait_for("all 2 modules ready")
    assert run.index("started monitor") < run.index("base ready") < run.index("monitor may start: its needs are ready")
    assert run.index("monitor may start") < run.index("[monitor]") < run.index("monitor ready")


def test_early_spawn_is_refused_for_a_command(tmp_path: Path, counter) -> None:
    app = tmp_path / "app.yaml"
    app.write_text(f"name: t\nmodules:\n  - id: c\n    command: {counter('c')}\n    spawn: early\n")
    with pytest.raises(AppError, match=r"app.yaml:3: modules.c: spawn: early is for a `module`"):
        load_app(app)
