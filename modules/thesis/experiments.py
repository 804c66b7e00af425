"""The experiments of chapter 7, each an app of its own, and how each is judged against the thesis.

An experiment runs its app (`runner.run_app`, sized by parameter overrides: full size, or `quick`
for the test suite) and reads what the app left — recordings for 7.1 and 7.2, the planner's
`summary.json` for 7.3 — into `Row`s. The analysis uses the library's blocks exactly as
`cgda select/learn/recognize` do; the thesis's expected outcomes are written here, once, with the
section they come from.
"""
from __future__ import annotations

import json
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from shared.files import write_atomic

from .report import Row, Verdict
from .runner import AppRun, Overrides, run_app

# 7.1: what the thesis discards on the block task (section 7.1, before 7.1.1)
THESIS_BAD_DEMOS = (9, 10)
THESIS_BAD_FEATURES = ("x2", "y2", "x1-x2", "y1-y2")
# The lab's physical limits for the block features (mm), for the "physical" normalization.
BLOCK_LIMITS: dict[str, tuple[float, float]] = {
    **{f"x{i}": (500.0, 3000.0) for i in (1, 2)}, **{f"y{i}": (-2000.0, 2000.0) for i in (1, 2)},
    **{f"z{i}": (-1000.0, 1000.0) for i in (1, 2)},
    "x1-x2": (-2500.0, 2500.0), "y1-y2": (-4000.0, 4000.0), "z1-z2": (-2000.0, 2000.0),
    "|x1-x2|": (0.0, 2500.0), "|y1-y2|": (0.0, 4000.0), "|z1-z2|": (0.0, 2000.0), "dist": (0.0, 5120.0),
}
# 7.2: the recognized actions and the tracked object's features (Table 7.2; Table 7.3 keeps X Y Z)
ACTIONS = ("move", "rotate", "clean", "paint")
SPATIAL = ("X", "Y", "Z")
MIN_RATIO = 10.0        # the thesis: 1-3 orders of magnitude between the own action and the best wrong one


def _natural(path: Path) -> list[int | str]:
    return [int(p) if p.isdigit() else p for p in re.split(r"(\d+)", str(path))]


def data_logs(folder: Path) -> list[Path]:
    """The recorder's complete `data.log` files under `folder`, one per demonstration, in recording
    order (an incomplete one, cut by a crash, is named in a warning and left out)."""
    from shared.cgda.data import complete_recordings

    files = sorted(folder.rglob("data.log"), key=_natural)
    return [files[i] for i in complete_recordings([(str(f), [f]) for f in files])]


@dataclass(frozen=True)
class Experiment:
    """One experiment of chapter 7: its app, how to size it, and how to read what it left."""
    key: str
    title: str
    app: Path
    timeout: float                                        # seconds for the full run (quick: a third)
    sizes: Callable[[bool, int, Path], Overrides]         # (quick, seed, folder) → overrides
    analyse: Callable[[Path, AppRun], list[Row]]

    def run(self, folder: Path, quick: bool, seed: int) -> list[Row]:
        """Runs the app into `folder` and judges it; a failed run is a row saying so, with its log."""
        run = run_app(self.app, self.sizes(quick, seed, folder), folder, self.timeout / (3 if quick else 1))
        try:
            return self.analyse(folder, run)
        except Exception as e:          # whatever went wrong, the report says it and goes on
            return [Row(f"{self.key} {self.title}", "see the other rows", f"exit {run.returncode} after "
                        f"{run.seconds:.0f} s; analysis failed: {e}; log {run.log.relative_to(folder.parent)}",
                        Verdict.FAILED)]


# ------------------------------------------------------------------------------------------- 7.1

def _blocks_sizes(quick: bool, seed: int, folder: Path) -> Overrides:
    demo: dict[str, Any] = {"seed": seed}
    if quick:
        demo["duration"] = 1.0
    return {"recorder": {"dir": str(folder / "demos")}, "demonstrator": demo}


def _zrow(names: Sequence[str], scores: np.ndarray, threshold: float) -> str:
    return ", ".join(f"{n} {z:+.2f}" for n, z in zip(names, scores) if z > threshold)


def _blocks(folder: Path, run: AppRun) -> list[Row]:
    from shared.cgda import plots
    from shared.cgda.data import read_demonstrations
    from shared.cgda.dmf import DemonstrationSelector, FeatureSelector, Normalization, Reduction

    files = data_logs(folder / "demos")
    if len(files) < 3:
        raise RuntimeError(f"{len(files)} recordings in {folder / 'demos'} (app exit {run.returncode})")
    demos = read_demonstrations(files, limits=BLOCK_LIMITS)
    rows = []
    labels = [str(i + 1) for i in range(len(demos))]
    selectors = {r: DemonstrationSelector(reduction=r).fit(demos) for r in (Reduction.COLUMNS, Reduction.ROWS)}
    for (reduction, sel), figure in zip(selectors.items(), ("7.4", "7.5")):
        discarded = tuple(int(i) + 1 for i in sel.discarded_)
        name = f"fig{figure.replace('.', '_')}-demonstrations-{reduction}.png"
        plots.zscores(labels, sel.scores_, sel.filter.threshold, folder / name,
                      f"Demonstration selection, summing {reduction}, no normalization")
        rows.append(Row(
            f"7.1 DMF demonstration selector, summing {reduction} (Fig. {figure})",
            "of 10 demonstrations (8 right, 2 wrong), 9 and 10 discarded (§7.1, α = 0.5)",
            f"{len(demos)} recorded through the camera; discarded {list(discarded)} "
            f"(z: {_zrow(labels, sel.scores_, sel.filter.threshold) or 'none above α'})",
            Verdict.REPRODUCED if discarded == THESIS_BAD_DEMOS else Verdict.NOT_REPRODUCED,
            (f"{folder.name}/{name}",)))
    kept = demos.subset(selectors[Reduction.COLUMNS].kept_)      # the thesis's selector, then features
    table: dict[str, tuple[str, ...]] = {}
    lines = []
    for norm in Normalization:
        fs = FeatureSelector(normalization=norm).fit(kept)
        table[str(norm)] = fs.discarded_
        lines.append(f"{norm}: " + "  ".join(f"{n} {z:+.2f}{'' if n in fs.kept_ else ' (discarded)'}"
                                             for n, z in zip(fs.feature_names_, fs.scores_)))
        if norm is Normalization.NONE:
            plots.zscores(list(fs.feature_names_), fs.scores_, fs.filter.threshold,
                          folder / "fig7_6-features.png", "Feature selection, no normalization")
            rows.append(Row(
                "7.1 DMF feature selector, no normalization (Fig. 7.6)",
                f"discards {', '.join(THESIS_BAD_FEATURES)}; keeps the rest (§7.1)",
                f"discarded {list(fs.discarded_)} (z: {_zrow(fs.feature_names_, fs.scores_, fs.filter.threshold)})",
                Verdict.REPRODUCED if set(fs.discarded_) == set(THESIS_BAD_FEATURES) else Verdict.NOT_REPRODUCED,
                (f"{folder.name}/fig7_6-features.png",)))
    write_atomic(folder / "table7_1-feature-zscores.txt", "\n".join(lines) + "\n")
    rows.append(Row("7.1 feature selector per normalization (Table 7.1)",
                    "z-scores with normalized data (its page is missing from the thesis text)",
                    "; ".join(f"{n}: discards {', '.join(d) or 'none'}" for n, d in table.items()),
                    Verdict.SHOWN, (f"{folder.name}/table7_1-feature-zscores.txt",)))
    return rows


# ------------------------------------------------------------------------------------------- 7.2

def _recognition_sizes(quick: bool, seed: int, folder: Path) -> Overrides:
    demo: dict[str, Any] = {"seed": seed}
    if quick:
        demo.update(count=3, duration=2.0)
    return {"recorder": {"dir": str(folder / "demos")}, "demonstrator": demo}


def _recognition(folder: Path, run: AppRun) -> list[Row]:
    from shared.cgda import plots
    from shared.cgda.data import DemonstrationSet, read_demonstration
    from shared.cgda.generalization import Generalizer
    from shared.cgda.recognition import cost_matrix
    from shared.scripted import RECOGNITION_PERIOD

    recorded = {a: data_logs(folder / "demos" / a) for a in ACTIONS}
    short = {a: len(f) for a, f in recorded.items() if len(f) < 3}
    if short:
        raise RuntimeError(f"too few recordings per action: {short} (app exit {run.returncode})")
    rows = []
    for title, table, names in (("all features (Table 7.2)", "7.2", None),
                                ("spatial features X Y Z (Table 7.3)", "7.3", SPATIAL)):
        models, queries = [], []
        for action, files in recorded.items():
            demos = [read_demonstration(f) for f in files]
            if names is not None:
                demos = [d.select(names) for d in demos]
            models.append(Generalizer(period=RECOGNITION_PERIOD).fit(DemonstrationSet(demos[:-1]),
                                                                     action.upper()).model_)
            queries.append(demos[-1])
        for metric in ("dtw", "euclidean"):
            m = cost_matrix(queries, models, metric)
            own = np.diag(m)
            wrong = np.where(np.eye(len(m), dtype=bool), np.inf, m).min(axis=1)
            ratio = wrong / np.maximum(own, 1e-12)
            right = int((m.argmin(axis=1) == np.arange(len(m))).sum())
            fig = f"table{table.replace('.', '_')}-{metric}.png"
            plots.cost_matrix(m, list(ACTIONS), [a.upper() for a in ACTIONS], folder / fig, f"{metric} cost")
            features = ", ".join(models[0].feature_names)
            claim = ("every query matches its own action, by 1-3 orders of magnitude (Table 7.2)"
                     if table == "7.2" else "still all correct with spatial features only (Table 7.3)")
            dtw = metric == "dtw"                   # the thesis's tables are DTW cost matrices
            rows.append(Row(
                f"7.2 recognition, {title}, {metric.upper()}",
                claim if dtw else f"beyond the thesis (its DTW tables: {claim})",
                f"{right}/{len(m)} matched; best wrong / own cost {ratio.min():.3g}-{ratio.max():.3g}× "
                f"({len(recorded[ACTIONS[0]]) - 1} generalized at {RECOGNITION_PERIOD:g} s intervals + 1 query per "
                f"action; {features})",
                Verdict.SHOWN if not dtw else Verdict.REPRODUCED
                if right == len(m) and ratio.min() >= (MIN_RATIO if table == "7.2" else 1.0) else Verdict.NOT_REPRODUCED,
                (f"{folder.name}/{fig}",)))
    return rows


# ------------------------------------------------------------------------------------------- 7.3

def summaries(folder: Path, run: AppRun) -> list[dict[str, Any]]:
    """Every planner report's `summary.json` under `folder/runs`, in the order the jobs ran."""
    found = sorted((folder / "runs").rglob("summary.json"), key=lambda p: p.stat().st_mtime)
    if not found:
        raise RuntimeError(f"no planner report under {folder / 'runs'} (app exit {run.returncode})")
    return [json.loads(p.read_text()) for p in found]


def _planner_sizes(quick: dict[str, Any], full: dict[str, Any]) -> Callable[[bool, int, Path], Overrides]:
    """Sizes for a planner app: its outputs inside the experiment's folder, the seed, `quick` or `full`."""
    def sizes(is_quick: bool, seed: int, folder: Path) -> Overrides:
        return {"planner": {"library": str(folder / "library"), "runs": str(folder / "runs"),
                            "seed": seed, **(quick if is_quick else full)}}
    return sizes


def _job(s: dict[str, Any]) -> str:
    """Strategy, optimizer and fitness as the execution used them (individual: Euclidean per point)."""
    metric = "euclidean" if s["strategy"] == "individual" else s["request"]["metric"]
    options = ", ".join(f"{k} {v}" for k, v in s["request"]["options"].items() if k != "max_evaluations")
    return f"{s['strategy']} evolution, {s['optimizer']}{f' ({options})' if options else ''}, {metric} fitness"


def _within(s: dict[str, Any]) -> str:
    tol = s.get("tolerance") or s["request"]["epsilon"]
    errors = np.array(s["simulated_error"])
    by = s.get("simulated_max_error_by_feature") or {}
    axes = ", ".join(f"{k} {v:.0f}" for k, v in by.items())
    text = (f"{int((errors < tol).sum())}/{len(errors)} points within {tol:g} mm, worst {errors.max():.1f} mm"
            f"{f' ({axes})' if axes else ''}; {s['evaluations']} evaluations")
    if "performed_max_error" in s:
        text += f"; performed on the dynamic simulation: worst {s['performed_max_error']:.1f} mm"
    return text


def _clean(folder: Path, run: AppRun) -> list[Row]:
    rows = []
    for s in summaries(folder, run):
        by = s.get("simulated_max_error_by_feature") or {}
        worst_axis = max(by, key=by.get) if by else None
        thesis_ga = s["optimizer"].startswith("ga")
        if s["strategy"] == "full":
            claim = "full evolution leaves an error in Z (§7.3.1, Fig. 7.10)"
            met = not s["success"] and worst_axis == "Z"
        else:
            claim = "individual evolution keeps every point within 20 mm (§7.3.1, Fig. 7.11)"
            met = bool(s["success"])
        verdict = (Verdict.REPRODUCED if met else Verdict.NOT_REPRODUCED) if thesis_ga else Verdict.SHOWN
        rows.append(Row(f"7.3.1 CLEAN, {_job(s)}", claim if thesis_ga else f"beyond the thesis (its GA: {claim})",
                        _within(s), verdict))
    return rows


def _paint(folder: Path, run: AppRun) -> list[Row]:
    rows = []
    for s in summaries(folder, run):
        thesis_feature = s["features"] == ["painted"]
        painted = s["squares_painted"]
        text = (f"{painted['simulated']}/{s['demonstrated_squares']} squares painted in simulation"
                + (f", {painted['performed']} performed" if "performed" in painted else "")
                + f", order {s['order_painted']['simulated']}; {s['evaluations']} evaluations")
        if thesis_feature:
            rows.append(Row(f"7.3.2 PAINT by IET, % painted, {s['optimizer']}",
                            "the squares painted, judged by their number (§7.3.2, Figs. 7.15-7.16)",
                            text, Verdict.REPRODUCED if s["success"] else Verdict.NOT_REPRODUCED))
        else:
            rows.append(Row(f"7.3.2 PAINT by IET, % painted and centroid (ours), {s['optimizer']}",
                            "beyond the thesis: the squares in the demonstrated order", text, Verdict.SHOWN))
        growth = s.get("time_per_point")
        if thesis_feature and growth:
            rows.append(Row("7.3.2 time per IET point (Fig. 7.14)",
                            "grows about linearly with the point (Fig. 7.14)",
                            f"{growth['verdict']}; evaluations per point: {growth['evaluations_verdict']}",
                            Verdict.REPRODUCED if growth["verdict"].startswith("grows") else Verdict.NOT_REPRODUCED,
                            tuple(str(p.relative_to(folder.parent)) for p in folder.rglob("time_per_point.png"))[:1]))
            if "lab_cumulative_evaluations" in growth:
                lab, ours = growth["lab_cumulative_evaluations"], growth["cumulative_evaluations"]
                rows.append(Row("7.3.2 evaluations to paint, beside the lab's steady-state GA",
                                f"the lab's run: {lab[-1]:g} evaluations to its last point, 94.4 % painted "
                                f"(xgnitive data-SST, its mean over runs)",
                                f"{ours[-1]:g} evaluations for {len(ours)} points, "
                                f"{s['squares_painted']['simulated']} squares painted", Verdict.SHOWN))
    return rows


EXPERIMENTS: tuple[Experiment, ...] = (
    Experiment("7.1", "DMF on the block task", Path("apps/thesis_blocks.yaml"), 240.0, _blocks_sizes, _blocks),
    Experiment("7.2", "recognition", Path("apps/thesis_recognition.yaml"), 600.0,
               _recognition_sizes, _recognition),
    Experiment("7.3.1", "CLEAN by full and individual evolution", Path("apps/thesis_clean.yaml"), 600.0,
               _planner_sizes(quick={"points": 3, "repetitions": 3, "max-evaluations": 200, "no-perform": True,
                                     "jobs": ["strategy=full optimizer=ga", "strategy=individual optimizer=cmaes"]},
                              full={"max-evaluations": 3000}), _clean),
    Experiment("7.3.2", "PAINT by IET", Path("apps/thesis_paint.yaml"), 600.0,
               _planner_sizes(quick={"order": [0, 1, 2], "repetitions": 3, "max-evaluations": 300,
                                     "no-perform": True}, full={}), _paint),
)
