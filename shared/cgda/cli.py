"""`cgda select`, `cgda learn`, `cgda recognize`: the CGDA library on folders of recordings.

FILES are demonstration files or folders of them (a recorded action folder gives one
`data.log` per demonstration, `info.log`s read for names and units); with `--streams`, several
stream folders per demonstration merged by timestamp. Heavy imports stay inside the commands so
that `cgda --help` is fast. Bad input ends the
command with `error: <file>: <what>` on stderr and exit status 2; data defects that do not
stop the work are printed as `warning: …` on stderr, so `--json` output on stdout stays
exact JSON. A recording the recorder did not close at the end of its demonstration (killed, or
stopped mid-demonstration) is skipped with a warning naming it, unless `--include-incomplete`.
"""
from __future__ import annotations

import json
import os
import warnings
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated, Any, Literal, Optional

import typer

Format = Literal["auto", "yarp", "lab", "csv"]
NormalizationName = Literal["none", "minmax", "standardized", "whole", "physical"]

_FILES = typer.Argument(..., help="Demonstration files, one per demonstration, or folders of "
                                   "them (recordings: their data.log files); with --streams, "
                                   "folders of stream folders.", show_default=False)
_FORMAT = typer.Option("--format", help="File layout; auto: CSV if there is a header, YARP "
                                        "if the first field is an integer id, else lab.")
_COLUMNS = typer.Option("--columns", help="Value columns by index (0 is the first value after "
                                          "the id/time columns) or name, e.g. 0,1,2 or x1,y1.")
_LIMIT = typer.Option("--limit", help="Physical limits NAME=LO:HI for physical normalization "
                                      "(repeatable).")
_STREAMS = typer.Option("--streams", help="Merge these stream folders of each demonstration by "
                                          "timestamp, e.g. teo/rightArm,paintSquaresOnScreen; "
                                          "each FILE is then a folder holding them (one "
                                          "demonstration per file name: icra2018's iron/, a "
                                          "recorded 001/), a folder of such folders (a recorded "
                                          "action), or FOLDER/NAME (the file NAME of each "
                                          "stream). Features are named STREAM/NAME.")
_PATTERN = typer.Option("--pattern", help="With --streams: the demonstration files in a stream "
                                          "folder.")
_STRICT = typer.Option("--strict", help="DMF exactly as given: fail when a selector cannot run on "
                                        "the set or its filter leaves fewer than the next block "
                                        "needs, instead of skipping it or keeping back the "
                                        "best-scoring ones with a warning.")
_INCOMPLETE = typer.Option("--include-incomplete", help="Keep recordings the recorder did not close "
                                                         "at the end of their demonstration (killed, "
                                                         "or stopped mid-demonstration); skipped with a "
                                                         "warning otherwise.")
_JSON = typer.Option("--json", help="Print the result as JSON on stdout.")
_PLOT = typer.Option("--plot", help="Write PNG figures into this directory.")


@contextmanager
def _reported() -> Iterator[None]:
    """Turns data errors into `error:` lines (exit 2) and warnings into `warning:` lines."""
    from .data import DataError
    from .library import LibraryError

    def show(message: Warning | str, category: type[Warning], *_: Any, **__: Any) -> None:
        typer.echo(f"warning: {message}", err=True)

    with warnings.catch_warnings():
        warnings.simplefilter("always")
        warnings.showwarning = show  # restored by catch_warnings
        try:
            yield
        except (DataError, LibraryError, ValueError) as e:
            typer.echo(f"error: {e}", err=True)
            raise typer.Exit(2) from None


def _limits(items: list[str] | None) -> dict[str, tuple[float, float]]:
    out = {}
    for item in items or []:
        name, _, rng = item.partition("=")
        lo, _, hi = rng.partition(":")
        try:
            out[name] = (float(lo), float(hi))
        except ValueError:
            raise ValueError(f"--limit {item!r}: expected NAME=LO:HI") from None
    return out


def _load(files: list[Path], format: str, columns: str | None, limit: list[str] | None,
          streams: str | None, pattern: str, include_incomplete: bool):
    """One demonstration per file (folders expanded), or per merged group with `streams`."""
    from .data import demonstration_files, parse_columns, read_demonstrations, read_streams
    if streams:
        return read_streams(files, _streams(streams), pattern, format,
                            include_incomplete=include_incomplete).pick(parse_columns(columns), _limits(limit))
    return read_demonstrations(demonstration_files(files), format, parse_columns(columns),
                               _limits(limit), include_incomplete)


def _streams(text: str) -> list[str]:
    return [s.strip().strip("/") for s in text.split(",") if s.strip()]


def _labels(sources: Sequence[str]) -> list[str]:
    """Short names of `sources` for figures: what is left after their common folder."""
    try:
        common = os.path.commonpath(sources) if len(sources) > 1 else None
    except ValueError:                        # absolute and relative paths mixed
        common = None
    return [os.path.relpath(s, common) if common else Path(s).name for s in sources]


def _selectors(alpha: float, filter_: str, passes: int, demo_norm: str, feature_norm: str,
               reduction: str, dissimilarity: str, mapping: str, strict: bool):
    from .dmf import DemonstrationSelector, FeatureSelector, MedianMADFilter, ZScoreFilter
    filt = ZScoreFilter(alpha) if filter_ == "zscore" else MedianMADFilter(alpha)
    return (DemonstrationSelector(demo_norm, reduction, dissimilarity, mapping, filt, passes,
                                  strict=strict),
            FeatureSelector(feature_norm, dissimilarity, mapping, filt, passes, strict=strict))


def _emit(data: dict[str, Any]) -> None:
    typer.echo(json.dumps(data, allow_nan=False))


def _selection_json(demos, selection) -> dict[str, Any]:
    demo_sel, feat_sel = selection.demonstrations, selection.features
    out: dict[str, Any] = {"skipped": list(selection.skipped)}
    if demo_sel is not None:
        out["demonstrations"] = [
            {"source": s, "z": float(z), "kept": bool(i in demo_sel.kept_),
             "kept_back": bool(i in demo_sel.kept_back_)}
            for i, (s, z) in enumerate(zip(demos.sources, demo_sel.scores_))]
    if feat_sel is not None:
        out["features"] = [{"name": n, "z": float(z), "kept": n in feat_sel.kept_,
                            "kept_back": n in feat_sel.kept_back_}
                           for n, z in zip(feat_sel.feature_names_, feat_sel.scores_)]
    return out


def _print_selection(demos, selection) -> None:
    from rich.console import Console
    from rich.table import Table

    console = Console()
    data = _selection_json(demos, selection)
    for title, key, label, selector in (
            ("Demonstrations", "demonstrations", "source", selection.demonstrations),
            ("Features", "features", "name", selection.features)):
        if selector is None:
            continue
        table = Table(title=f"{title} (discard z > {selector.filter.threshold:g})")
        for col in ("", "z-score", "kept"):
            table.add_column(col)
        for row in data[key]:
            kept = ("[yellow]kept back[/yellow]" if row["kept_back"] else "yes") if row["kept"] \
                else "[red]no[/red]"
            table.add_row(row[label], f"{row['z']:+.3f}", kept)
        console.print(table)
    for reason in selection.skipped:
        console.print(f"skipped: {reason}")


def _plot_selection(directory: Path, demos, demo_sel, feat_sel) -> None:
    from . import plots
    if demo_sel is not None:
        plots.zscores(_labels(demos.sources), demo_sel.scores_,
                      demo_sel.filter.threshold, directory / "demonstration-zscores.png",
                      "Demonstration selection")
    if feat_sel is not None:
        plots.zscores(list(feat_sel.feature_names_), feat_sel.scores_,
                      feat_sel.filter.threshold, directory / "feature-zscores.png",
                      "Feature selection")


def select_cmd(
    files: Annotated[list[Path], _FILES],
    format: Annotated[Format, _FORMAT] = "auto",
    columns: Annotated[Optional[str], _COLUMNS] = None,
    limit: Annotated[Optional[list[str]], _LIMIT] = None,
    alpha: Annotated[float, typer.Option(help="Filter threshold: z > alpha is "
                                              "discarded (k for --filter mad).")] = 0.5,
    filter_: Annotated[Literal["zscore", "mad"], typer.Option(
        "--filter", help="zscore (thesis) or median/MAD (robust alternative).")] = "zscore",
    passes: Annotated[int, typer.Option(help="Filtering passes.", min=1)] = 1,
    demo_normalization: Annotated[NormalizationName, typer.Option()] = "none",
    feature_normalization: Annotated[NormalizationName, typer.Option(
        help="Lab code: physical (with --limit).")] = "none",
    reduction: Annotated[Literal["columns", "rows"], typer.Option(
        help="Summing columns (per time step) or rows (per feature).")] = "columns",
    dissimilarity: Annotated[Literal["dtw", "euclidean"], typer.Option()] = "dtw",
    mapping: Annotated[Literal["sum", "total"], typer.Option(
        help="total: divided by the grand total (lab code).")] = "sum",
    strict: Annotated[bool, _STRICT] = False,
    streams: Annotated[Optional[str], _STREAMS] = None,
    pattern: Annotated[str, _PATTERN] = "data*.log",
    include_incomplete: Annotated[bool, _INCOMPLETE] = False,
    json_: Annotated[bool, _JSON] = False,
    plot: Annotated[Optional[Path], _PLOT] = None,
) -> None:
    """DMF: print demonstration and feature z-scores and what is kept."""
    from .dmf import select
    with _reported():
        demos = _load(files, format, columns, limit, streams, pattern, include_incomplete)
        selection = select(demos, *_selectors(alpha, filter_, passes, demo_normalization,
                                              feature_normalization, reduction, dissimilarity,
                                              mapping, strict))
        if plot is not None:
            _plot_selection(plot, demos, selection.demonstrations, selection.features)
        if json_:
            _emit(_selection_json(demos, selection))
        else:
            _print_selection(demos, selection)


def learn_cmd(
    files: Annotated[list[Path], _FILES],
    name: Annotated[str, typer.Option(help="Action name (file name in the library).")],
    library: Annotated[Path, typer.Option(help="Action library directory.")],
    format: Annotated[Format, _FORMAT] = "auto",
    columns: Annotated[Optional[str], _COLUMNS] = None,
    limit: Annotated[Optional[list[str]], _LIMIT] = None,
    period: Annotated[float, typer.Option(help="Seconds of mean duration per "
                                               "interval.")] = 1.0,
    interval_rule: Annotated[Literal["thesis", "lab"], typer.Option(
        help="thesis: round(mean/period); lab: int(mean(ceil(d)))//period, "
             "half-open.")] = "thesis",
    kernel: Annotated[Literal["linear", "thin_plate_spline", "cubic", "quintic",
                              "multiquadric", "inverse_multiquadric", "inverse_quadratic",
                              "gaussian"], typer.Option(help="RBF kernel.")] = "linear",
    degree: Annotated[Optional[int], typer.Option(
        help="RBF polynomial degree; -1 none (with multiquadric: the lab's scipy Rbf).")
    ] = None,
    no_select: Annotated[bool, typer.Option("--no-select", help="Skip DMF.")] = False,
    alpha: Annotated[float, typer.Option(help="DMF threshold.")] = 0.5,
    feature_normalization: Annotated[NormalizationName, typer.Option()] = "none",
    strict: Annotated[bool, _STRICT] = False,
    streams: Annotated[Optional[str], _STREAMS] = None,
    pattern: Annotated[str, _PATTERN] = "data*.log",
    include_incomplete: Annotated[bool, _INCOMPLETE] = False,
    json_: Annotated[bool, _JSON] = False,
    plot: Annotated[Optional[Path], _PLOT] = None,
) -> None:
    """DMF then generalization; saves the action in the library."""
    from .generalization import Generalizer, learn
    from .library import ActionLibrary, to_json
    with _reported():
        demos = _load(files, format, columns, limit, streams, pattern, include_incomplete)
        demo_sel, feat_sel = (None, None) if no_select else _selectors(
            alpha, "zscore", 1, "none", feature_normalization, "columns", "dtw", "sum", strict)
        model, selection = learn(demos, name, demo_sel, feat_sel,
                                 Generalizer(period, interval_rule, kernel, None, degree))
        path = ActionLibrary(library).save(model)
        if plot is not None:
            from . import plots
            _plot_selection(plot, demos, selection.demonstrations, selection.features)
            plots.generalization(selection.selected, model, plot)
        if json_:
            _emit(to_json(model))
        else:
            p = model.provenance
            typer.echo(f"{name}: {len(p.demonstrations)} demonstration(s) kept, "
                       f"{len(p.discarded_demonstrations)} discarded; features "
                       f"{', '.join(model.feature_names)}; {len(model.times)} interval "
                       f"points; mean duration {model.mean_duration:.2f} s -> {path}")


def recognize_cmd(
    files: Annotated[list[Path], typer.Argument(help="Query demonstration file(s).",
                                                show_default=False)],
    library: Annotated[Path, typer.Option(help="Action library directory.")],
    format: Annotated[Format, _FORMAT] = "auto",
    columns: Annotated[Optional[str], _COLUMNS] = None,
    metric: Annotated[Literal["dtw", "euclidean"], typer.Option(
        help="dtw: eq. 5.5; euclidean: eq. 5.6.")] = "dtw",
    streams: Annotated[Optional[str], _STREAMS] = None,
    pattern: Annotated[str, _PATTERN] = "data*.log",
    include_incomplete: Annotated[bool, _INCOMPLETE] = False,
    json_: Annotated[bool, _JSON] = False,
    plot: Annotated[Optional[Path], _PLOT] = None,
) -> None:
    """Rank the library's actions by cost against each query (cheapest first).

    With one query, --json prints {"ranking": [{"action", "cost"}, …]}; with several,
    {"queries": [{"file", "ranking"}, …]} ("file": the query's file, or its merged streams).
    """
    from .data import (complete_recordings, demonstration_files, parse_columns, read_demonstration,
                       read_streams)
    from .library import ActionLibrary
    from .recognition import cost_matrix
    with _reported():
        models = ActionLibrary(library).load_all()
        if streams:
            queries = list(read_streams(files, _streams(streams), pattern, format,
                                        include_incomplete=include_incomplete).pick(parse_columns(columns)))
        else:
            found = demonstration_files(files)
            queries = [read_demonstration(found[i], format, parse_columns(columns))
                       for i in complete_recordings([(str(f), [f]) for f in found], include_incomplete)]
        sources = [q.source for q in queries]
        matrix = cost_matrix(queries, models, metric)
        names = [m.name for m in models]
        rankings = [[{"action": names[j], "cost": float(row[j])} for j in row.argsort()]
                    for row in matrix]
        if plot is not None:
            from . import plots
            plots.cost_matrix(matrix, _labels(sources), names,
                              plot / "recognition-costs.png", f"{metric} cost")
        if json_:
            _emit({"ranking": rankings[0]} if len(queries) == 1 else
                  {"queries": [{"file": s, "ranking": r} for s, r in zip(sources, rankings)]})
            return
        for s, ranking in zip(sources, rankings):
            typer.echo(f"{s}: " + ", ".join(f"{r['action']} {r['cost']:.4g}"
                                            for r in ranking))
