"""The live fuzzer of the test suite (tests/fuzz/live.py) with many more samples, on any app.

Starts the app under its supervisor on a fresh loopback port and namespace, fuzzes every key its
modules listen to (`--samples` per key), and prints the table: samples, answers and failures per
key, then each kind of failure with the sample it is put down to. Sample i of a key is the same
for a seed on every run, so one failure is replayed alone with `--replay KEY:I` (several: repeat
the flag), on a fresh app.

    .venv/bin/python benchmarks/fuzz_stress.py [APP.yaml] [--samples 5000] [--seed 14] [--keys SUBSTRING]
    .venv/bin/python benchmarks/fuzz_stress.py --seed 14 --replay teoSim/leftArm/CartesianControl/rpc:74
    .venv/bin/python benchmarks/fuzz_stress.py --seed 14 --replay teoSim/hw/leftArm/state:181 --times 200
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tests.fuzz.live import App, Fuzzer, Report, Row  # noqa: E402


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("app", nargs="?", type=Path, default=ROOT / "apps" / "teo_sim.yaml")
    parser.add_argument("--samples", type=int, default=5000, help="samples per key")
    parser.add_argument("--seed", type=int, default=14)
    parser.add_argument("--robot", default="teo", help="the robot whose joint limits are checked")
    parser.add_argument("--keys", default="", help="fuzz only the keys containing this text")
    parser.add_argument("--replay", action="append", default=[], metavar="KEY:I",
                        help="send only sample I of KEY (as the table names it) and show what it did")
    parser.add_argument("--times", type=int, default=1, help="with --replay: send each sample this many times "
                        "(a stream's module reads the newest sample only: 200 makes sure it takes one)")
    parser.add_argument("--show", action="store_true", help="with --replay: print each sample's whole payload")
    args = parser.parse_args()

    replay: dict[str, list[int]] = {}
    for item in args.replay:
        key, _, index = item.rpartition(":")
        replay.setdefault(key, []).append(int(index))
    started = time.monotonic()
    with tempfile.TemporaryDirectory(prefix="fuzz-") as tmp, App(args.app.resolve(), Path(tmp) / "run") as app:
        print(f"{args.app.name} up in {time.monotonic() - started:.1f} s on {app.endpoint} (namespace {app.namespace})")
        fuzzer = Fuzzer(app, robot=args.robot, seed=args.seed)
        try:
            def progress(row: Row) -> None:
                print(f"  {row.target.key}: {row.samples} samples, {len(row.failures)} failures, "
                      f"{row.seconds:.1f} s", flush=True)

            if replay:
                runs = []
                for key, indices in replay.items():
                    for i in indices:
                        print(f"{key} {fuzzer.sample(key, i).describe(10_000 if args.show else 400)}")
                    runs.append(fuzzer.run([i for i in indices for _ in range(args.times)],
                                           only=lambda t, key=key: t.key == key, progress=progress))
                report = Report(args.seed, [r for run in runs for r in run.rows],
                                [f for run in runs for f in run.final])
            else:
                report = fuzzer.run(args.samples, only=lambda t: args.keys in t.key, progress=progress)
        finally:
            fuzzer.close()
        print(report.table())
        if report.failures:
            print(f"\nsupervisor output (last lines):\n{app.output(30)}")
    print(f"{time.monotonic() - started:.0f} s in all")
    return 1 if report.failures else 0


if __name__ == "__main__":
    raise SystemExit(main())
