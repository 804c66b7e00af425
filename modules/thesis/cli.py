"""`cgda thesis [--quick] [--seeds N]`: every experiment of chapter 7 through the system, one report."""
from __future__ import annotations

import time
from dataclasses import replace
from pathlib import Path
from typing import Annotated, Optional

import typer

# Chapter 7 sections that are not in the project yet, and the issue that brings them.
ABSENT = (("7.4 guided motor primitives and SICS (CLEAN, PAINT)", "Figs. 7.17-7.18: the action performed by "
           "primitives combined by SICS"),
          ("7.5 friction identification and compensation", "Figs. 7.21-7.22, eq. 6.12: friction fit; ZFZG below "
           "30-35 °/s"))


def thesis(
    quick: Annotated[bool, typer.Option("--quick", help="reduced sizes (fewer, shorter demonstrations and "
                                                        "points), for the test suite")] = False,
    seeds: Annotated[int, typer.Option("--seeds", min=1, help="seeds per experiment (0, 1, …)")] = 1,
    only: Annotated[Optional[str], typer.Option("--only", help="comma-separated experiments, e.g. 7.1,7.3.2",
                                                show_default=False)] = None,
    out: Annotated[Optional[Path], typer.Option("--out", help="report folder; default runs/thesis-<time>",
                                                show_default=False)] = None,
) -> None:
    """Reproduce chapter 7: run every experiment's app and write one report beside the thesis's results.

    The report folder's README.md is a table experiment | thesis result | ours | verdict, with the figures.
    Exit 1 if an experiment failed to run."""
    from rich.console import Console
    from rich.table import Table

    from . import report
    from .experiments import EXPERIMENTS

    asked = None if only is None else set(only.split(","))
    chosen = [e for e in EXPERIMENTS if asked is None or e.key in asked]
    unknown = (asked or set()) - {e.key for e in EXPERIMENTS}
    if unknown or not chosen:
        typer.echo(f"error: --only: unknown experiment(s) {sorted(unknown)}; "
                   f"choose from {', '.join(e.key for e in EXPERIMENTS)}", err=True)
        raise typer.Exit(2)
    folder = out or Path("runs") / f"thesis-{time.strftime('%Y%m%d-%H%M%S')}"
    console = Console()
    rows: list[report.Row] = []
    start = time.monotonic()
    for experiment in chosen:
        for seed in range(seeds):
            name = experiment.key if seeds == 1 else f"{experiment.key}-seed{seed}"
            console.print(f"[bold]{experiment.key}[/bold] {experiment.title}"
                          + ("" if seeds == 1 else f", seed {seed}") + " …")
            t0 = time.monotonic()
            got = experiment.run(folder / name, quick, seed)
            if seeds > 1:
                got = [replace(r, experiment=f"{r.experiment} (seed {seed})") for r in got]
            rows += got
            console.print(f"  {time.monotonic() - t0:.0f} s: " + ", ".join(str(r.verdict) for r in got))
    if only is None:
        rows += [report.Row(name, claim, "issue #12 (kinesthetic teaching) brings it", report.Verdict.ABSENT)
                 for name, claim in ABSENT]
    readme = report.write(folder, rows, {"quick": quick, "seeds": seeds,
                                         "wall time": f"{time.monotonic() - start:.0f} s"})
    table = Table("experiment", "thesis", "ours", "verdict", show_lines=True)
    for r in rows:
        table.add_row(r.experiment, r.thesis, r.ours, str(r.verdict))
    console.print(table)
    console.print(f"report: {readme}")
    if any(r.verdict is report.Verdict.FAILED for r in rows):
        raise typer.Exit(1)
