"""Sweeps: `cgda run APP.yaml [MODULE.PARAM=VALUE]... --repeat N --seeds A..B`.

The app runs once per (seed, repetition), one run after another, each as its own `cgda run` in its
own folder under the sweep folder, so a run is exactly what a user would have started by hand (its
`app.yaml` copy, logs, exit code). The seed goes to the app's main module as the launch argument
`MAIN.seed=S`; a main module with a `runs` parameter (the planner) writes its reports into the run's
folder, where their `summary.json` files are read for the table (`sweep.md`, `sweep.json`). Runs
reuse the app's router port one after another; each run has ended before the next one starts.
"""
from __future__ import annotations

import json
import re
import signal
import statistics
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from modules.supervisor.app import App, AppError, check_app, read_app
from shared.launch import parse_overrides

_RANGE = re.compile(r"^(-?\d+)\.\.(-?\d+)$")
REPORTS = "reports"
"""The sub-folder of a run where the main module's `runs` parameter points."""


def parse_seeds(text: str) -> list[int]:
    """`0..9` (inclusive) or `1,5,7` → the seeds; AppError naming the option otherwise."""
    text = text.strip()
    if match := _RANGE.match(text):
        first, last = int(match.group(1)), int(match.group(2))
        if first > last:
            raise AppError(f"command line: --seeds {text}: the range is empty ({first} > {last})")
        return list(range(first, last + 1))
    try:
        return [int(word) for word in text.split(",")]
    except ValueError:
        raise AppError(f"command line: --seeds {text!r}: expected A..B or a comma list of integers, "
                       f"e.g. 0..9 or 1,5,7") from None


@dataclass(frozen=True)
class PlannedRun:
    """One run of a sweep: its folder name under the sweep folder and its seed (None: the app's own)."""
    label: str
    seed: int | None


@dataclass(frozen=True)
class Sweep:
    """The runs of a sweep, checked before any starts."""
    app_file: Path
    app: App
    launch_args: list[str]
    runs: list[PlannedRun]
    redirect_reports: bool     # the main module has a `runs` parameter the user did not set

    @classmethod
    def plan(cls, app_file: Path, app: App, launch_args: list[str], repeat: int, seeds: str | None) -> Sweep:
        """The sweep's runs, its launch arguments checked with a run's seed and reports folder applied,
        so that a bad one fails here (AppError) rather than in every run."""
        seed_list = parse_seeds(seeds) if seeds is not None else None
        main = app.main
        overrides = parse_overrides(launch_args, AppError)
        if seed_list is not None:
            if main is None:
                raise AppError(f"command line: --seeds: {app_file} has no `main` module to give the seed to")
            if "seed" in overrides.get(main, {}):
                raise AppError(f"command line: --seeds and {main}.seed=… both set the seed; give one")
        seeds_run = [seed for seed in seed_list or [None] for _ in range(repeat)]
        width = len(str(len(seeds_run)))
        runs = [PlannedRun(f"{k:0{width}d}" + ("" if seed is None else f"-seed{seed}"), seed)
                for k, seed in enumerate(seeds_run, 1)]
        spec = app.module(main) if main is not None else None
        redirect = spec is not None and isinstance(spec.parameters, dict) and "runs" in spec.parameters \
            and "runs" not in overrides.get(main, {})
        sweep = cls(app_file, app, launch_args, runs, redirect)
        check_app(read_app(app_file, parse_overrides(sweep.args_for(runs[0], Path(".")), AppError), "command line"),
                  app_file)
        return sweep

    def args_for(self, run: PlannedRun, folder: Path) -> list[str]:
        """The launch arguments of one run: the user's, then its seed and its reports folder (as JSON,
        which is YAML, so the path comes back exactly)."""
        extra = [] if run.seed is None else [f"{self.app.main}.seed={run.seed}"]
        if self.redirect_reports:
            extra.append(f"{self.app.main}.runs={json.dumps(str((folder / REPORTS).resolve()))}")
        return [*self.launch_args, *extra]

    def run(self, folder: Path, flags: list[str]) -> int:
        """Runs every planned run in turn (`flags`: --listen/--namespace for each), writes the table;
        0 when every run ran and exited 0. SIGINT or SIGTERM stops the current run and the sweep."""
        folder.mkdir(parents=True, exist_ok=True)
        rows: list[dict[str, Any]] = []
        current: list[subprocess.Popen[bytes]] = []
        stopped = False

        def on_signal(_signum: int, _frame: object) -> None:
            nonlocal stopped
            stopped = True
            for proc in current:
                proc.send_signal(signal.SIGINT)      # the supervisor stops its modules on SIGINT

        previous = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
        try:
            for k, planned in enumerate(self.runs, 1):
                if stopped:
                    break
                run_folder = folder / planned.label
                argv = [sys.executable, "-m", "modules.cli", "run", str(self.app_file),
                        *self.args_for(planned, run_folder), "--run-dir", str(run_folder), *flags]
                print(f"[sweep] run {k} of {len(self.runs)}: {' '.join(argv[3:])}", flush=True)
                started = time.monotonic()
                # its own session: a Ctrl-C reaches the sweep, which passes one SIGINT on
                current.append(subprocess.Popen(argv, start_new_session=True))
                code = current[0].wait()
                current.clear()
                rows.append(_row(planned, run_folder, code, time.monotonic() - started, stopped))
                print(f"[sweep] run {k} of {len(self.runs)} exited with code {code}", flush=True)
        finally:
            for sig, handler in previous.items():
                signal.signal(sig, handler)
        table = {"app": self.app.name, "app_file": str(self.app_file), "launch_args": self.launch_args,
                 "planned": len(self.runs), "stopped": stopped, "runs": rows, "totals": _totals(rows, len(self.runs))}
        (folder / "sweep.json").write_text(json.dumps(table, indent=1))
        (folder / "sweep.md").write_text(_markdown(table))
        print(f"[sweep] {table['totals']['successes']}/{len(self.runs)} runs succeeded; table in "
              f"{folder / 'sweep.md'}", flush=True)
        return 0 if not stopped and all(r["success"] for r in rows) and len(rows) == len(self.runs) else 1


def _row(planned: PlannedRun, folder: Path, code: int, seconds: float, stopped: bool) -> dict[str, Any]:
    """One run: its exit code, and the evaluations and wall time its reports give (summed over the
    jobs of a run; None without a report)."""
    reports, note = [], None
    for path in sorted(folder.rglob("summary.json"), key=lambda p: p.stat().st_mtime):
        try:
            summary = json.loads(path.read_text())
            reports.append((int(summary["evaluations"]), float(summary["wall_seconds"])))
        except (OSError, ValueError, KeyError, TypeError) as exc:
            note = f"{path}: unreadable report ({type(exc).__name__}: {exc})"
    return {"run": planned.label, "seed": planned.seed, "exit_code": code, "success": code == 0 and not stopped,
            "stopped": stopped, "reports": len(reports),
            "evaluations": sum(e for e, _ in reports) if reports else None,
            "report_seconds": round(sum(s for _, s in reports), 2) if reports else None,
            "run_seconds": round(seconds, 2), "folder": str(folder), **({"note": note} if note else {})}


def _spread(values: list[float]) -> dict[str, float] | None:
    if not values:
        return None
    return {"mean": round(statistics.fmean(values), 2), "min": min(values), "max": max(values)}


def _totals(rows: list[dict[str, Any]], planned: int) -> dict[str, Any]:
    return {"successes": sum(r["success"] for r in rows), "runs": len(rows), "planned": planned,
            **{key: _spread([r[key] for r in rows if r[key] is not None])
               for key in ("evaluations", "report_seconds", "run_seconds")}}


def _markdown(table: dict[str, Any]) -> str:
    def cell(value: Any) -> str:
        return "—" if value is None else str(value)

    def spread(key: str) -> str:
        s = table["totals"][key]
        return "—" if s is None else f"mean {s['mean']:g} ({s['min']:g}–{s['max']:g})"

    totals = table["totals"]
    lines = [f"# Sweep of {table['app']} ({table['app_file']})", "",
             f"launch arguments: {' '.join(table['launch_args']) or 'none'}; "
             f"{totals['runs']} of {totals['planned']} runs{' (stopped)' if table['stopped'] else ''}", "",
             "| run | seed | exit code | success | evaluations | report s | run s |",
             "|---|---|---|---|---|---|---|"]
    lines += [f"| {r['run']} | {cell(r['seed'])} | {r['exit_code']} | {'yes' if r['success'] else 'no'} | "
              f"{cell(r['evaluations'])} | {cell(r['report_seconds'])} | {r['run_seconds']} |" for r in table["runs"]]
    lines += ["", f"successes {totals['successes']}/{totals['planned']}; evaluations {spread('evaluations')}; "
                  f"report s {spread('report_seconds')}; run s {spread('run_seconds')}", ""]
    return "\n".join(lines)
