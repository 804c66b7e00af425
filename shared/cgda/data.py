"""Demonstration data (thesis ch. 4, 7.1): demonstrations, readers and stream alignment.

A demonstration is a time series of named object features. Files come in three layouts:
YARP datadumper logs (`id timestamp values…`), the lab's headerless recorder files
(`t values…`) and CSV with a header. Several streams of one demonstration, each recorded on
its own clock and rate, are aligned onto common times by `align_streams`.

Bad input raises `DataError` naming the file and line; suspicious but usable data (identical
demonstrations, streams whose clocks disagree) is reported with a `DataWarning`. The set readers
skip a recording the recorder did not close at the end of its demonstration (`recording_state`),
with a `DataWarning` naming it, unless asked to keep it.
"""
from __future__ import annotations

import csv
import re
import warnings
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from enum import StrEnum
from pathlib import Path

import numpy as np

__all__ = [
    "DataError", "DataWarning", "Feature", "Demonstration", "DemonstrationSet", "FileFormat",
    "YarpLog", "read_info", "read_yarp_log", "read_yarp", "read_lab", "read_csv", "read_demonstration", "read_demonstrations",
    "align_streams", "read_stream_folders", "read_streams", "parse_columns", "demonstration_files",
    "Recording", "recording_state", "complete_recordings",
]

Column = int | str


class DataError(ValueError):
    """Input data that cannot be used; the message names the file, line or feature."""


class DataWarning(UserWarning):
    """Data that is usable but suspicious (duplicates, disagreeing clocks)."""


@dataclass(frozen=True)
class Feature:
    """A named object feature; `limits` are the sensor's physical range (eq. 4.4)."""

    name: str
    unit: str = ""
    limits: tuple[float, float] | None = None


@dataclass(frozen=True, eq=False)
class Demonstration:
    """One demonstration: `t` (N,) seconds, `values` (N, M), one `Feature` per column."""

    t: np.ndarray
    values: np.ndarray
    features: tuple[Feature, ...]
    source: str

    def __post_init__(self) -> None:
        t = np.asarray(self.t, dtype=float)
        values = np.asarray(self.values, dtype=float)
        if values.ndim == 1:
            values = values[:, None]
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "values", values)
        object.__setattr__(self, "features", tuple(self.features))
        where = self.source
        if t.ndim != 1 or values.ndim != 2 or len(t) != len(values):
            raise DataError(f"{where}: times {t.shape} and values {values.shape} do not match")
        if values.shape[1] != len(self.features):
            raise DataError(f"{where}: {values.shape[1]} value columns but "
                            f"{len(self.features)} feature names")
        if len(t) < 2:
            raise DataError(f"{where}: {len(t)} sample(s); a demonstration needs at least 2")
        if len({f.name for f in self.features}) != len(self.features):
            raise DataError(f"{where}: duplicate feature names {[f.name for f in self.features]}")
        bad = ~np.isfinite(values)
        if bad.any() or not np.isfinite(t).all():
            row = int(np.argmax(bad.any(axis=1) | ~np.isfinite(t)))
            cols = [self.features[c].name for c in np.flatnonzero(bad[row])] or ["time"]
            raise DataError(f"{where}: sample {row} has non-finite {', '.join(cols)}")
        back = np.flatnonzero(np.diff(t) < 0)
        if back.size:
            raise DataError(f"{where}: time goes backwards at sample {back[0] + 1} "
                            f"({t[back[0]]:.6f} -> {t[back[0] + 1]:.6f})")
        if t[-1] == t[0]:
            raise DataError(f"{where}: all samples share one timestamp")

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0])

    @property
    def feature_names(self) -> tuple[str, ...]:
        return tuple(f.name for f in self.features)

    def normalized_time(self) -> np.ndarray:
        """Time rescaled to [0, 1] (thesis 5.1.1)."""
        return (self.t - self.t[0]) / self.duration

    def select(self, names: Sequence[str]) -> Demonstration:
        """The same demonstration restricted to `names`, in that order."""
        index = {n: i for i, n in enumerate(self.feature_names)}
        missing = [n for n in names if n not in index]
        if missing:
            raise DataError(f"{self.source}: no feature(s) {missing}; it has {list(index)}")
        cols = [index[n] for n in names]
        return Demonstration(self.t, self.values[:, cols], tuple(self.features[c] for c in cols),
                             self.source)


class DemonstrationSet(Sequence[Demonstration]):
    """Demonstrations of one action sharing one feature list (names, units, limits)."""

    def __init__(self, demonstrations: Sequence[Demonstration]) -> None:
        self._demos = tuple(demonstrations)
        if not self._demos:
            raise DataError("no demonstrations given")
        first = self._demos[0]
        for demo in self._demos[1:]:
            if demo.feature_names != first.feature_names:
                raise DataError(f"{demo.source}: features {list(demo.feature_names)} differ from "
                                f"{list(first.feature_names)} of {first.source}")
        _warn_identical([d.source for d in self._demos], [(d.t, d.values) for d in self._demos],
                        "demonstrations")

    def __len__(self) -> int:
        return len(self._demos)

    def __getitem__(self, i):  # type: ignore[override]
        if isinstance(i, slice):
            return self.subset(range(len(self._demos))[i])
        return self._demos[i]

    def __iter__(self) -> Iterator[Demonstration]:
        return iter(self._demos)

    @property
    def features(self) -> tuple[Feature, ...]:
        return self._demos[0].features

    @property
    def feature_names(self) -> tuple[str, ...]:
        return self._demos[0].feature_names

    @property
    def sources(self) -> tuple[str, ...]:
        return tuple(d.source for d in self._demos)

    @property
    def durations(self) -> np.ndarray:
        return np.array([d.duration for d in self._demos])

    def require(self, count: int, what: str) -> None:
        """Raises a `DataError` naming the files when fewer than `count` demonstrations."""
        if len(self) < count:
            raise DataError(f"{what} needs at least {count} demonstrations; got {len(self)} "
                            f"({', '.join(self.sources)})")

    @classmethod
    def _derived(cls, demonstrations: Sequence[Demonstration]) -> DemonstrationSet:
        """A set made from a checked one: not checked (nor warned about) again."""
        out = cls.__new__(cls)
        out._demos = tuple(demonstrations)
        return out

    def subset(self, indices: Sequence[int]) -> DemonstrationSet:
        if len(indices) == 0:
            raise DataError(f"no demonstrations left of {', '.join(self.sources)}")
        return DemonstrationSet._derived([self._demos[i] for i in indices])

    def select_features(self, names: Sequence[str]) -> DemonstrationSet:
        return DemonstrationSet._derived([d.select(names) for d in self._demos])

    def pick(self, columns: Sequence[Column] | None = None,
             limits: Mapping[str, tuple[float, float]] | None = None) -> DemonstrationSet:
        """The features `columns` (index or name; all when None), with physical `limits`."""
        first = self._demos[0]
        names = [first.feature_names[i] for i in _pick(Path(first.source), first.feature_names,
                                                        columns)]
        return DemonstrationSet._derived([with_limits(d.select(names), limits or {})
                                          for d in self._demos])


def _warn_identical(labels: Sequence[str], arrays: Sequence[tuple[np.ndarray, ...]],
                    what: str) -> None:
    for i in range(len(arrays)):
        for j in range(i + 1, len(arrays)):
            if all(a.shape == b.shape and np.array_equal(a, b)
                   for a, b in zip(arrays[i], arrays[j])):
                warnings.warn(f"{what} {labels[i]} and {labels[j]} are identical; one of them is "
                              f"probably a copy of the other", DataWarning, stacklevel=3)


# ----------------------------------------------------------------------------------- readers

class FileFormat(StrEnum):
    """On-disk layouts; AUTO picks CSV for a header line, YARP for a whole-number id column."""

    AUTO = "auto"
    YARP = "yarp"
    LAB = "lab"
    CSV = "csv"


def parse_columns(text: str | None) -> list[Column] | None:
    """`"0,2,x1"` -> `[0, 2, "x1"]` (digits are indices, anything else a name)."""
    if not text:
        return None
    items = [c.strip() for c in text.split(",") if c.strip()]
    return [int(c) if c.isdigit() else c for c in items]


def _read_numeric_rows(path: Path) -> np.ndarray:
    """Whitespace-separated numbers, one sample a line; errors name the line.

    A malformed last line without an end of line is what a crash leaves while a line is being
    written: it is dropped with a `DataWarning` instead of refusing the whole file.
    """
    rows: list[list[float]] = []
    first_line = 0
    with path.open() as f:
        for lineno, line in enumerate(f, 1):
            tokens = line.split()
            if not tokens or tokens[0].startswith("#"):
                continue
            try:
                row = _numbers(path, lineno, tokens, rows[0] if rows else None, first_line)
            except DataError:
                if line.endswith("\n"):
                    raise
                warnings.warn(f"{path}:{lineno}: last line is cut short (no end of line; a crash?); "
                              f"dropped", DataWarning, stacklevel=4)
                break
            if not rows:
                first_line = lineno
            rows.append(row)
    if not rows:
        raise DataError(f"{path}: empty file (no samples)")
    return np.array(rows)


def _numbers(path: Path, lineno: int, tokens: list[str], first: list[float] | None,
             first_line: int) -> list[float]:
    """One line's numbers, checked against the first sample's width."""
    try:
        row = [float(tok) for tok in tokens]
    except ValueError:
        bad = next(tok for tok in tokens if not _is_float(tok))
        raise DataError(f"{path}:{lineno}: {bad!r} is not a number") from None
    if first is not None and len(row) != len(first):
        raise DataError(f"{path}:{lineno}: {len(row)} columns, but line {first_line} has {len(first)}")
    if not all(np.isfinite(row)):
        col = next(c for c, v in enumerate(row) if not np.isfinite(v))
        raise DataError(f"{path}:{lineno}: column {col} is {tokens[col]}")
    return row


def _is_float(tok: str) -> bool:
    try:
        float(tok)
    except ValueError:
        return False
    return True


def _pick(path: Path, names: Sequence[str], columns: Sequence[Column] | None) -> list[int]:
    """Indices of `columns` (index or name) among `names`; all of them when None."""
    if columns is None:
        return list(range(len(names)))
    picked = []
    for c in columns:
        if isinstance(c, int):
            if not 0 <= c < len(names):
                raise DataError(f"{path}: column {c} out of range; it has {len(names)} value "
                                f"columns (0..{len(names) - 1})")
            picked.append(c)
        elif c in names:
            picked.append(names.index(c))
        else:
            raise DataError(f"{path}: no column named {c!r}; columns are {list(names)}")
    return picked


def _demonstration(path: Path, t: np.ndarray, values: np.ndarray, features: Sequence[Feature],
                   columns: Sequence[Column] | None, units: Mapping[str, str] | None = None
                   ) -> Demonstration:
    """The demonstration of the picked `columns`; `units` (by name) override the file's."""
    cols = _pick(path, [f.name for f in features], columns)
    units = units or {}
    picked = tuple(Feature(features[c].name, units.get(features[c].name, features[c].unit)) for c in cols)
    return Demonstration(t, values[:, cols], picked, str(path))


def _split(path: Path, rows: np.ndarray, skip: int) -> tuple[np.ndarray, np.ndarray]:
    """Times (the last of `skip` leading columns) and values of a headerless file."""
    if rows.shape[1] <= skip:
        raise DataError(f"{path}: {rows.shape[1]} column(s); expected {skip} leading column(s) "
                        f"and at least one value")
    return rows[:, skip - 1], rows[:, skip:]


def _column_names(width: int) -> list[str]:
    """Headerless columns are named by their value index, the same at learning and recognition."""
    return [f"col{i}" for i in range(width)]


INFO_FILE = "info.log"
"""What YARP's datadumper (and our recorder) writes beside each `data.log`."""


def read_info(data: str | Path) -> dict[str, str]:
    """The `name: value` lines of the `info.log` beside a data file; {} when there is none.

    The recorder writes `key`, `schema`, `object`, `names` and `units`; datadumper's own
    `Type: Bottle;` and `[stamp] port [connected]` lines are kept or skipped alike.
    """
    path = Path(data).parent / INFO_FILE
    if not path.is_file():
        return {}
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise DataError(f"{path}: cannot read: {exc}") from None
    out = {}
    for line in text.splitlines():
        name, sep, value = line.partition(":")
        if sep and not line.startswith("["):
            key = name.strip()
            # the units' spacing is kept: "units:  mm" is an empty unit before "mm" (`_units`)
            out[key] = value.removeprefix(" ") if key == "units" else value.strip()
    return out


BEGIN, END = "begin", "end"
"""The recorder's `info.log` fields: `begin:` when a stream is opened, `end:` the last line written
when it is closed (after its data is on disk). A datadumper or lab log has neither."""


class Recording(StrEnum):
    """How a data file's recording ended, from the `begin:`/`end:` fields of its `info.log`."""

    COMPLETE = "complete"         # closed by the recorder when its demonstration ended
    INTERRUPTED = "interrupted"   # closed cleanly, but the recorder stopped mid-demonstration
    OPEN = "open"                 # begun, never closed: the recorder was killed (or still records)
    FOREIGN = "foreign"           # no markers (YARP's datadumper, the lab's logs): read as complete

    @property
    def complete(self) -> bool:
        """Whether readers take it without being asked to (`include_incomplete`)."""
        return self in (Recording.COMPLETE, Recording.FOREIGN)


_WHY = {Recording.INTERRUPTED: "the recorder was stopped before its demonstration ended",
        Recording.OPEN: "never closed by the recorder: it was killed, or is still recording"}


def recording_state(data: str | Path) -> Recording:
    """How the recording of `data` ended; a file without our markers is `FOREIGN`."""
    return _recording(read_info(data), Path(data))


def _recording(info: Mapping[str, str], data: Path) -> Recording:
    """The state the `info` read beside `data` gives; an `end:` of another word is refused."""
    if BEGIN not in info:
        return Recording.FOREIGN
    end = info.get(END)
    if end is None:
        return Recording.OPEN
    word = next(iter(end.split()), "")
    if word not in (Recording.COMPLETE, Recording.INTERRUPTED):
        raise DataError(f"{data.parent / INFO_FILE}: {END}: {end!r}; expected "
                        f"{Recording.COMPLETE} or {Recording.INTERRUPTED}")
    return Recording(word)


def complete_recordings(groups: Sequence[tuple[str, Sequence[Path]]], include_incomplete: bool = False
                        ) -> list[int]:
    """Indices of the demonstrations (label, its files) to read: those whose every file is
    complete, or all with `include_incomplete`; each incomplete one is named in a `DataWarning`."""
    keep = []
    for i, (label, files) in enumerate(groups):
        cut = [(f, s) for f in files if not (s := recording_state(f)).complete]
        if cut:
            why = "; ".join(_WHY[s] if len(files) == 1 else f"{f}: {_WHY[s]}" for f, s in cut)
            action = "kept (--include-incomplete)" if include_incomplete else \
                "skipped (--include-incomplete keeps it)"
            warnings.warn(f"{label}: incomplete recording ({why}); {action}", DataWarning, stacklevel=3)
        if include_incomplete or not cut:
            keep.append(i)
    if groups and not keep:
        raise DataError(f"no complete recordings among the {len(groups)} given (all incomplete: "
                        f"{', '.join(label for label, _ in groups)}); --include-incomplete keeps them")
    return keep


@dataclass(frozen=True, eq=False)
class YarpLog:
    """A datadumper data file as recorded: stamps `t` (N,), `values` (N, M), the features its
    `info.log` names (`col0…` without one) and that file's other lines (key, schema, object)."""

    t: np.ndarray
    values: np.ndarray
    features: tuple[Feature, ...]
    info: Mapping[str, str]
    source: Path

    @property
    def recording(self) -> Recording:
        """How its recording ended (`recording_state`)."""
        return _recording(self.info, self.source)


def read_yarp_log(path: str | Path) -> YarpLog:
    """A YARP datadumper log `id timestamp values…` and the `info.log` beside it, unchecked as
    a demonstration (one sample, or stamps out of order, can still be replayed)."""
    path = Path(path)
    t, values = _split(path, _read_numeric_rows(path), 2)
    info = read_info(path)
    width = values.shape[1]
    names = info.get("names", "").split() or _column_names(width)
    units = _units(path, info.get("units", ""), names)
    if len(names) != width or len(units) != width:
        raise DataError(f"{path.parent / INFO_FILE}: {len(names)} names / {len(units)} units for "
                        f"{width} value columns in {path}")
    return YarpLog(t, values, tuple(map(Feature, names, units)), info, path)


def _units(path: Path, line: str, names: Sequence[str]) -> list[str]:
    """The units of `names` from an info.log's `units:` value.

    A recorder joins the units with single spaces, so an empty unit shows as a doubled space;
    a line with fewer units than names (older tracker recordings gave only `dist` one) is
    read by those positions when they fit, else as no units, with a `DataWarning`.
    """
    units = line.split()
    if not units:
        return [""] * len(names)
    if len(units) >= len(names):
        return units
    by_position = line.split(" ")
    read = by_position if len(by_position) == len(names) else [""] * len(names)
    given = [f"{n} [{u}]" for n, u in zip(names, read) if u]
    warnings.warn(f"{path.parent / INFO_FILE}: {len(units)} unit(s) for {len(names)} names; "
                  f"read as {', '.join(given) if given else 'no units'}, the rest without a "
                  f"unit", DataWarning, stacklevel=4)
    return read


def read_yarp(path: str | Path, columns: Sequence[Column] | None = None,
              units: Mapping[str, str] | None = None) -> Demonstration:
    """A YARP datadumper log `id timestamp values…`; value column 0 follows the timestamp.

    Columns are named and given units by the `names:` and `units:` lines of an `info.log`
    beside the file (as the recorder writes it), else `col0, col1, …` by value index.
    """
    log = read_yarp_log(path)
    return _demonstration(log.source, log.t, log.values, log.features, columns, units)


def read_lab(path: str | Path, columns: Sequence[Column] | None = None,
             units: Mapping[str, str] | None = None) -> Demonstration:
    """The lab recorder's headerless `t values…` file; value column 0 follows the time."""
    path = Path(path)
    t, values = _split(path, _read_numeric_rows(path), 1)
    return _demonstration(path, t, values, tuple(map(Feature, _column_names(values.shape[1]))), columns, units)


_UNIT = re.compile(r"^(?P<name>.*?)\s*\[(?P<unit>[^\]]*)\]\s*$")


def read_csv(path: str | Path, columns: Sequence[Column] | None = None) -> Demonstration:
    """CSV with a header; the first column is time in seconds. `name [unit]` sets a unit."""
    path = Path(path)
    with path.open(newline="") as f:
        lines = [(n, row) for n, row in enumerate(csv.reader(f), 1) if any(c.strip() for c in row)]
    if not lines:
        raise DataError(f"{path}: empty file (no header)")
    (_, header), body = lines[0], lines[1:]
    if len(header) < 2:
        raise DataError(f"{path}:1: header {header} needs a time column and a value column")
    if not body:
        raise DataError(f"{path}: header only, no samples")
    names, units = [], []
    for h in header[1:]:
        m = _UNIT.match(h.strip())
        names.append(m["name"] if m else h.strip())
        units.append(m["unit"] if m else "")
    rows = []
    for lineno, row in body:
        if len(row) != len(header):
            raise DataError(f"{path}:{lineno}: {len(row)} fields, header has {len(header)}")
        try:
            values = [float(c) for c in row]
        except ValueError:
            bad = next(c for c in row if not _is_float(c))
            raise DataError(f"{path}:{lineno}: {bad!r} is not a number") from None
        bad_cols = [header[c] for c, v in enumerate(values) if not np.isfinite(v)]
        if bad_cols:
            raise DataError(f"{path}:{lineno}: {', '.join(bad_cols)} not finite")
        rows.append(values)
    data = np.array(rows)
    return _demonstration(path, data[:, 0], data[:, 1:], tuple(map(Feature, names, units)), columns)


def _detect(path: Path, probe: int = 20) -> FileFormat:
    """CSV if the first data line is not numeric; YARP if the first field of the first
    `probe` lines is always a whole number (an id, -1 when none); else lab (time first)."""
    lines: list[str] = []
    with path.open() as f:
        for line in f:
            if line.strip() and not line.startswith("#"):
                lines.append(line)
                if len(lines) == probe:
                    break
    if not lines:
        raise DataError(f"{path}: empty file (no samples)")
    tokens = lines[0].split()
    if "," in lines[0] or not all(_is_float(t) for t in tokens):
        return FileFormat.CSV
    ids = [line.split()[0] for line in lines]
    whole = all(_is_float(i) and float(i).is_integer() for i in ids)
    return FileFormat.YARP if whole and len(tokens) >= 3 else FileFormat.LAB


def read_demonstration(path: str | Path, format: FileFormat | str = FileFormat.AUTO,
                       columns: Sequence[Column] | None = None) -> Demonstration:
    """Reads one demonstration file in `format` (see `FileFormat`)."""
    path = Path(path)
    if not path.is_file():
        raise DataError(f"{path}: no such file")
    fmt = FileFormat(format)
    if fmt is FileFormat.AUTO:
        fmt = _detect(path)
    reader = {FileFormat.YARP: read_yarp, FileFormat.LAB: read_lab, FileFormat.CSV: read_csv}[fmt]
    return reader(path, columns)


def read_demonstrations(paths: Sequence[str | Path], format: FileFormat | str = FileFormat.AUTO,
                        columns: Sequence[Column] | None = None,
                        limits: Mapping[str, tuple[float, float]] | None = None,
                        include_incomplete: bool = False) -> DemonstrationSet:
    """One demonstration per file, incomplete recordings skipped (see `complete_recordings`);
    `limits` attaches physical limits to features by name."""
    groups = [(str(p), [Path(p)]) for p in paths]
    demos = [read_demonstration(paths[i], format, columns)
             for i in complete_recordings(groups, include_incomplete)]
    if limits:
        demos = [with_limits(d, limits) for d in demos]
    return DemonstrationSet(demos)


def with_limits(demo: Demonstration, limits: Mapping[str, tuple[float, float]]) -> Demonstration:
    """`demo` with physical limits set on the named features."""
    if not limits:
        return demo
    unknown = set(limits) - set(demo.feature_names)
    if unknown:
        raise DataError(f"{demo.source}: limits given for unknown feature(s) {sorted(unknown)}")
    features = tuple(Feature(f.name, f.unit, tuple(map(float, limits[f.name])))
                     if f.name in limits else f for f in demo.features)
    return Demonstration(demo.t, demo.values, features, demo.source)


DEMO_SUFFIXES = (".csv", ".log", ".txt")
RECORDED = "data.log"
"""The file the recorder (and datadumper) writes per key, beside its `info.log`."""
_DEMO_FOLDER = re.compile(r"^\d{3,}$")  # the recorder's demonstration folders: 001, 002, …


def demonstration_files(sources: Sequence[str | Path]) -> list[Path]:
    """Files given one by one or as folders, one file per demonstration.

    A folder holding recordings (`<action>/<NNN>/<key>/data.log`, as `modules/recorder`
    writes them) gives its `data.log` files, one per demonstration folder `NNN` (or the
    folder itself); any other folder gives its *.csv / *.log / *.txt, `info.log` excepted.
    """
    files: list[Path] = []
    for source in sources:
        path = Path(source)
        if path.is_file():
            files.append(path)
        elif path.is_dir():
            files += _folder_files(path)
        else:
            raise DataError(f"{path}: no such file or folder")
    return files


def _folder_files(folder: Path) -> list[Path]:
    by_demo: dict[Path, list[Path]] = {}
    for f in sorted(folder.rglob(RECORDED), key=lambda f: _natural(f.as_posix())):
        demo = next((p for p in f.relative_to(folder).parents if _DEMO_FOLDER.match(p.name)),
                    Path("."))
        by_demo.setdefault(folder / demo, []).append(f)
    for demo, found in by_demo.items():
        if len(found) > 1:
            streams = sorted(f.parent.relative_to(demo).as_posix() for f in found)
            raise DataError(f"{demo}: {len(found)} recorded streams ({', '.join(streams)}); a "
                            f"demonstration is one file here: give one stream's {RECORDED} "
                            f"files, or merge the streams (cgda learn --streams)")
    if by_demo:
        return [found[0] for found in by_demo.values()]
    loose = sorted((f for f in folder.iterdir()
                    if f.is_file() and f.suffix in DEMO_SUFFIXES and f.name != INFO_FILE),
                   key=lambda f: _natural(f.name))
    if not loose:
        raise DataError(f"{folder}: no demonstration files ({RECORDED} under it, or "
                        f"{' / '.join('*' + x for x in DEMO_SUFFIXES)})")
    return loose


# --------------------------------------------------------------------------------- alignment

@dataclass(frozen=True)
class AlignmentTolerance:
    """When to warn: stream starts further apart than `start_s`, durations off by `duration`."""

    start_s: float = 1.0
    duration: float = 0.05


def align_streams(streams: Mapping[str, Demonstration], period: float | None = None,
                  source: str = "", tolerance: AlignmentTolerance = AlignmentTolerance()
                  ) -> Demonstration:
    """Several streams of one demonstration on common times.

    Each stream keeps its own clock: it is rebased to its own first sample (recorders on
    different hosts disagree by minutes), then linearly interpolated onto a grid from 0 to
    the shortest stream's duration with `period` (default: the coarsest stream's median
    sample period). Features are named `<stream>/<feature>`. Disagreeing starts or
    durations are reported as a `DataWarning`.
    """
    if not streams:
        raise DataError(f"{source}: no streams to align")
    names = list(streams)
    starts = {n: float(s.t[0]) for n, s in streams.items()}
    durations = {n: s.duration for n, s in streams.items()}
    # The reference clock is the one most streams agree on (the first stream on a tie).
    agree = {n: sum(abs(starts[n] - s) <= tolerance.start_s for s in starts.values())
             for n in names}
    reference = starts[max(names, key=lambda n: agree[n])]
    median_duration = float(np.median(list(durations.values())))
    for n in names:
        offset = starts[n] - reference
        if abs(offset) > tolerance.start_s:
            warnings.warn(f"{source}: stream {n} starts {offset:+.1f} s from the others' clock "
                          f"({streams[n].source}); aligned on its own first sample",
                          DataWarning, stacklevel=2)
        if abs(durations[n] - median_duration) > tolerance.duration * median_duration:
            warnings.warn(f"{source}: stream {n} lasts {durations[n]:.1f} s but the others "
                          f"{median_duration:.1f} s ({streams[n].source}); aligned onto the "
                          f"common {min(durations.values()):.1f} s", DataWarning, stacklevel=2)
    if period is None:
        period = max(float(np.median(np.diff(s.t))) for s in streams.values())
    if not period > 0:
        raise DataError(f"{source}: alignment period must be > 0, got {period}")
    end = min(durations.values())
    grid = np.arange(0.0, end + period * 1e-9, period)
    columns, features = [], []
    for n in names:
        s = streams[n]
        t = s.t - s.t[0]
        keep = np.concatenate(([True], np.diff(t) > 0))  # np.interp needs increasing times
        for c, f in enumerate(s.features):
            columns.append(np.interp(grid, t[keep], s.values[keep, c]))
            features.append(Feature(f"{n}/{f.name}", f.unit, f.limits))
    return Demonstration(grid, np.column_stack(columns), tuple(features), source)


def read_stream_folders(action_dir: str | Path, pattern: str = "data-*.log",
                        format: FileFormat | str = FileFormat.YARP,
                        names: Mapping[str, Sequence[str]] | None = None,
                        units: Mapping[str, Sequence[str]] | None = None,
                        period: float | None = None, include_incomplete: bool = False
                        ) -> DemonstrationSet:
    """A folder per stream (e.g. `jr3/`, `teo/leftArm/`), one file per demonstration.

    Files of one demonstration share their name (`data-1.log` in every stream folder).
    `names`/`units` give per stream the names/units of its value columns. Identical files
    within a stream are reported as a `DataWarning`.
    """
    root = Path(action_dir)
    files = sorted(root.rglob(pattern))
    if not files:
        raise DataError(f"{root}: no files matching {pattern!r}")
    by_stream: dict[str, dict[str, Path]] = {}
    for f in files:
        by_stream.setdefault(f.parent.relative_to(root).as_posix(), {})[f.name] = f
    return _merged(_by_name(root, by_stream), format, names, units, period, include_incomplete)


def read_streams(sources: Sequence[str | Path], streams: Sequence[str],
                 pattern: str = "data*.log", format: FileFormat | str = FileFormat.AUTO,
                 period: float | None = None, include_incomplete: bool = False) -> DemonstrationSet:
    """Demonstrations whose `streams` (folders, e.g. `teo/rightArm`) are merged by timestamp.

    Each source is one of
    - a folder holding the stream folders, each with one file per demonstration matching
      `pattern`, files of one demonstration sharing their name (`iron/` of icra2018, or one
      recorded demonstration `001/` with `<stream>/data.log`);
    - a folder of such folders (a recorded action: `clean/001`, `clean/002`, …);
    - `FOLDER/NAME`: the file NAME in each stream folder of FOLDER (one demonstration).
    Streams are aligned as `align_streams` does, clock offsets reported as a `DataWarning`.
    """
    if not streams:
        raise DataError("no streams given to merge")
    groups: list[tuple[str, dict[str, Path]]] = []
    for source in map(Path, sources):
        if source.is_dir() and all((source / s).is_dir() for s in streams):
            groups += _stream_files(source, streams, pattern)
        elif source.is_dir():
            demos = sorted((d for d in source.iterdir()
                            if d.is_dir() and all((d / s).is_dir() for s in streams)),
                           key=lambda d: _natural(d.name))
            if not demos:
                missing = [s for s in streams if not (source / s).is_dir()]
                raise DataError(f"{source}: no stream folder(s) {missing}, nor sub-folders "
                                f"holding {list(streams)}")
            for d in demos:
                groups += _stream_files(d, streams, pattern)
        else:
            missing = [s for s in streams if not (source.parent / s / source.name).is_file()]
            if missing:
                raise DataError(f"{source}: no such file or folder, and no "
                                f"{source.name} in stream folder(s) {missing} of {source.parent}")
            groups.append((source.as_posix(),
                           {s: source.parent / s / source.name for s in streams}))
    return _merged(groups, format, None, None, period, include_incomplete)


def _stream_files(folder: Path, streams: Sequence[str], pattern: str
                  ) -> list[tuple[str, dict[str, Path]]]:
    """The demonstrations of the stream folders `streams` of `folder`, by file name."""
    by_stream = {}
    for stream in streams:
        found = {f.name: f for f in sorted((folder / stream).glob(pattern))
                 if f.is_file() and f.name != INFO_FILE}
        if not found:
            raise DataError(f"{folder / stream}: no files matching {pattern!r}")
        by_stream[stream] = found
    return _by_name(folder, by_stream)


def _by_name(root: Path, by_stream: Mapping[str, Mapping[str, Path]]
             ) -> list[tuple[str, dict[str, Path]]]:
    """One (label, stream -> file) per file name, which every stream must have."""
    demo_names = sorted(set().union(*(s.keys() for s in by_stream.values())), key=_natural)
    for stream, found in by_stream.items():
        missing = [d for d in demo_names if d not in found]
        if missing:
            raise DataError(f"{root / stream}: missing {missing} present in other streams")
    return [(f"{root.as_posix()}/*/{d}", {s: by_stream[s][d] for s in by_stream})
            for d in demo_names]


def _merged(groups: Sequence[tuple[str, Mapping[str, Path]]], format: FileFormat | str,
            names: Mapping[str, Sequence[str]] | None,
            units: Mapping[str, Sequence[str]] | None, period: float | None,
            include_incomplete: bool) -> DemonstrationSet:
    """The demonstrations of `groups` (label, stream -> file) whose streams are all complete
    (`complete_recordings`), each stream read and named, identical files within a stream
    reported, then aligned."""
    if not groups:
        raise DataError("no demonstrations to merge")
    keep = complete_recordings([(label, list(files.values())) for label, files in groups],
                               include_incomplete)
    groups = [groups[i] for i in keep]
    loaded = [{s: _named(read_demonstration(f, format), s, names, units) for s, f in files.items()}
              for _, files in groups]
    for stream in groups[0][1]:
        _warn_identical([files[stream].as_posix() for _, files in groups],
                        [(d[stream].t, d[stream].values) for d in loaded],
                        f"stream {stream}: files")
    return DemonstrationSet([align_streams(d, period, source=label)
                             for (label, _), d in zip(groups, loaded)])


def _named(demo: Demonstration, stream: str, names: Mapping[str, Sequence[str]] | None,
           units: Mapping[str, Sequence[str]] | None) -> Demonstration:
    given = (names or {}).get(stream)
    if given is None:
        return demo
    if len(given) != len(demo.features):
        raise DataError(f"{demo.source}: {len(demo.features)} value columns but {len(given)} "
                        f"names given for stream {stream}: {list(given)}")
    unit_list = (units or {}).get(stream) or [""] * len(given)
    features = tuple(Feature(n, u) for n, u in zip(given, unit_list, strict=True))
    return Demonstration(demo.t, demo.values, features, demo.source)


def _natural(name: str) -> list[int | str]:
    return [int(p) if p.isdigit() else p for p in re.split(r"(\d+)", name)]
