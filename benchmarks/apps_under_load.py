"""The main jobs on a busy machine: N runs of each app with one CPU hog per core beside it.

Each app runs as a user starts it, through `cgda run APP --repeat N` (a sweep: one run after
another, each its own supervisor, on a fresh loopback port), while `--hogs` busy processes (default
one per core) spin beside it; the hogs are ended by pid when the sweep ends. Reported per app:
successes / N (exit code 0: PAINT's 16 squares in order, CLEAN's every point within 20 mm), the
evaluations and wall times of the runs (the sweep's table, `sweep.md` in the output folder), and
the controller's watchdog warnings ("command stream silent") in the run logs, which the target
wants at 0 now that the planner sends the winner as one trajectory. Target: 10/10 for each app.

    python benchmarks/apps_under_load.py [--runs 10] [--apps apps/paint_iet.yaml apps/clean_ec.yaml]
                                         [--hogs 2] [--out DIR]
"""
from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import psutil

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from modules.supervisor.process import end_processes                 # noqa: E402
from shared.bus import free_endpoint                                  # noqa: E402

WATCHDOG = "command stream silent"


def spin() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)        # ended by pid: quietly, no traceback
    while True:
        pass


def sweep(app: Path, runs: int, out: Path) -> dict:
    argv = [sys.executable, "-m", "modules.cli", "run", str(app), "--repeat", str(runs),
            "--run-dir", str(out), "--listen", free_endpoint()]
    subprocess.run(argv, cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT)}, check=False)
    table = json.loads((out / "sweep.json").read_text())
    table["watchdog_warnings"] = sum(log.read_text(errors="replace").count(WATCHDOG)
                                     for log in out.rglob("*.log"))
    return table


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--runs", type=int, default=10)
    parser.add_argument("--apps", nargs="+", type=Path, default=[Path("apps/paint_iet.yaml"), Path("apps/clean_ec.yaml")])
    parser.add_argument("--hogs", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()
    out = args.out or Path(tempfile.mkdtemp(prefix="under-load-"))
    hogs = [multiprocessing.Process(target=spin, daemon=True) for _ in range(args.hogs)]
    for h in hogs:
        h.start()
    results = {}
    try:
        for app in args.apps:
            t0 = time.monotonic()
            results[app.stem] = sweep(app, args.runs, out / app.stem)
            results[app.stem]["sweep_seconds"] = time.monotonic() - t0
    finally:
        end_processes([psutil.Process(h.pid) for h in hogs if h.pid is not None], timeout=2)
    print(f"\n{args.hogs} busy processes beside each run; tables in {out}")
    for name, t in results.items():
        totals = t["totals"]
        run_s, evals = totals["run_seconds"], totals["evaluations"]
        print(f"{name}: {totals['successes']}/{t['planned']} succeeded "
              f"({'target met' if totals['successes'] == t['planned'] else 'target NOT met'}); "
              f"run s mean {run_s['mean']:.0f} [{run_s['min']:.0f}-{run_s['max']:.0f}]; "
              + (f"evaluations mean {evals['mean']:.0f} [{evals['min']}-{evals['max']}]; " if evals else "")
              + f"watchdog warnings {t['watchdog_warnings']}")
        for row in t["runs"]:
            if not row["success"]:
                print(f"  run {row['run']} exited {row['exit_code']}: see {row['folder']}")


if __name__ == "__main__":
    main()
