"""The chapter-7 report: one table *experiment | thesis result | ours | verdict*, as Markdown and JSON."""
from __future__ import annotations

from dataclasses import asdict, dataclass, field
from enum import StrEnum
from pathlib import Path

from shared.files import write_atomic, write_json


class Verdict(StrEnum):
    REPRODUCED = "reproduced"
    NOT_REPRODUCED = "not reproduced"
    SHOWN = "shown (beyond the thesis, or its page is missing)"
    FAILED = "failed to run"
    ABSENT = "not in the project yet"


@dataclass(frozen=True)
class Row:
    """One claim of the thesis set beside what this run measured."""
    experiment: str            # "7.1 DMF, block task: demonstrations"
    thesis: str                # the thesis's result, with its section / table / figure
    ours: str                  # what we measured, with the numbers
    verdict: Verdict
    figures: tuple[str, ...] = field(default=())   # paths relative to the report folder


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def write(folder: Path, rows: list[Row], header: dict[str, object]) -> Path:
    """Writes `README.md` (the table, then the figures) and `results.json`; returns the README's path."""
    folder.mkdir(parents=True, exist_ok=True)
    counts = {v: sum(r.verdict is v for r in rows) for v in Verdict}
    lines = ["# Chapter 7, reproduced", "",
             ", ".join(f"{k}: {v}" for k, v in header.items()), "",
             "; ".join(f"{n} {v}" for v, n in counts.items() if n), "",
             "| experiment | thesis result | ours | verdict |", "|---|---|---|---|"]
    lines += [f"| {_cell(r.experiment)} | {_cell(r.thesis)} | {_cell(r.ours)} | {r.verdict} |" for r in rows]
    figures = [(r.experiment, f) for r in rows for f in r.figures]
    if figures:
        lines += ["", "## Figures", ""]
        lines += [f"- {name}: ![{Path(f).stem}]({f})" for name, f in figures]
    readme = folder / "README.md"
    write_atomic(readme, "\n".join(lines) + "\n")
    write_json(folder / "results.json",
               {"header": header, "rows": [{**asdict(r), "verdict": str(r.verdict)} for r in rows]}, indent=2)
    return readme
