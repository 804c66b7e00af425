"""`cgda --help` wall time against a bare typer app with the same commands, side by side.

The bare app is generated from `modules.cli.COMMANDS`: the same command names and help lines, a
no-op function behind each, and no project import; it is what any typer CLI costs (Python,
typer, rich). `cgda ls --help` is measured beside the bare `ls --help` (both cost more than the
top-level help: typer imports pydantic to build a command's options). The contenders run as
fresh processes, interleaved in alternating order for several rounds after one warm-up each.
Prints each one's median and its per-round ratio to the bare one (median and range); the
issue's target is `cgda --help` ≤ 1.3× the bare app.

    .venv/bin/python benchmarks/cli_startup.py [--rounds 15]
"""
from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from modules.cli import COMMANDS, cgda  # noqa: E402

BARE = '''import typer

app = typer.Typer(no_args_is_help=True, add_completion=False)


@app.callback()
def cgda() -> None:
    {doc!r}


for name, help in {commands!r}:
    app.command(name, help=help)(lambda: None)
app()
'''


def wall(argv: list[str]) -> float:
    """Seconds from spawning `argv` to its exit; it must succeed."""
    start = time.perf_counter()
    subprocess.run(argv, cwd=ROOT, stdout=subprocess.DEVNULL, check=True)
    return time.perf_counter() - start


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--rounds", type=int, default=15, help="interleaved runs of every contender")
    args = p.parse_args()
    script = Path(sys.executable).parent / "cgda"
    if not script.is_file():
        sys.exit(f"no {script}: install the project first (bash .ci/setup)")
    with tempfile.TemporaryDirectory() as tmp:
        bare = Path(tmp) / "bare_cli.py"
        bare.write_text(BARE.format(doc=cgda.__doc__, commands=[(n, h) for n, h, _ in COMMANDS]))
        pairs = [("--help",), ("ls", "--help")]
        contenders = {f"{who} {' '.join(pair)}": [*argv, *pair]
                      for pair in pairs for who, argv in (("bare", [sys.executable, str(bare)]),
                                                          ("cgda", [str(script)]))}
        times: dict[str, list[float]] = {name: [] for name in contenders}
        for argv in contenders.values():
            wall(argv)   # warm-up: bytecode caches and the page cache, for both alike
        for r in range(args.rounds):
            order = list(contenders.items())
            for name, argv in order if r % 2 == 0 else reversed(order):
                times[name].append(wall(argv))
    print(f"medians of {args.rounds} interleaved rounds; ratio = cgda / bare typer in the same round")
    for pair in pairs:
        command = " ".join(pair)
        base, ours = times[f"bare {command}"], times[f"cgda {command}"]
        ratios = [o / b for o, b in zip(ours, base)]
        print(f"  {command:<10} bare {statistics.median(base) * 1000:6.1f} ms   "
              f"cgda {statistics.median(ours) * 1000:6.1f} ms   ratio median {statistics.median(ratios):.2f}× "
              f"(range {min(ratios):.2f}–{max(ratios):.2f})")
    print("target: cgda --help ≤ 1.3× the bare typer app")


if __name__ == "__main__":
    main()
