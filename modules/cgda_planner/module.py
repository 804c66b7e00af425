"""The CGDA planner module: an action library on disk; learn, recognize and execute jobs.

    python -m modules.cgda_planner --library library --runs runs
    python -m modules.cgda_planner --demos paint --execute PAINT --strategy iet --exit   # one experiment

Keys: `cgda/planner/rpc` (and `<name>/rpc`): `learn NAME FILE…`, `recognize FILE`, `actions`,
`execute ACTION [--strategy full|individual|iet] [--optimizer ga|cmaes] [--arm A] [--joints (…)]
[--seed N] …`, `job`, `cancel`; `cgda/planner/progress` (PlannerProgress, after every optimizer
batch). One job runs at a time, on a worker thread; the checkpoint in its run folder is rewritten
after every point, so a planner restarted with `--resume` (or asked the same `execute` again)
carries on from the last decided point.
"""
from __future__ import annotations

import argparse
import json
import threading
import time
from pathlib import Path
from typing import Any


from shared.bus import RpcError
from shared.cgda.data import DataError, read_demonstration, read_demonstrations
from shared.cgda.dmf import DemonstrationSelector, FeatureSelector
from shared.cgda.generalization import Generalizer, learn
from shared.cgda.library import ActionLibrary, LibraryError
from shared.cgda.recognition import rank
from shared.contracts.planner import PROGRESS_KEY, RPC_KEY, PlannerProgress
from shared.module import Module
from shared.robot import load_robot
from shared.scene import load_scene

from . import demonstrations
from .features import FeatureError, FeatureMap
from .job import EXIT_FAILED, ExecuteRequest, Job, JobState, RequestError
from .report import RunFolder, RunFolderError

DEMO_SUFFIXES = (".csv", ".log", ".txt")


def demonstration_files(sources: list[Any]) -> list[Path]:
    """Files given one by one or as folders (their *.csv / *.log / *.txt, sorted)."""
    files: list[Path] = []
    for s in sources:
        p = Path(str(s))
        if p.is_dir():
            found = sorted(f for f in p.iterdir() if f.suffix in DEMO_SUFFIXES)
            if not found:
                raise RpcError(f"{p}: no demonstration files ({', '.join(DEMO_SUFFIXES)})")
            files += found
        elif p.is_file():
            files.append(p)
        else:
            raise RpcError(f"{p}: no such file or folder")
    return files


class Planner(Module):
    """Learns actions from demonstrations and executes them by evolution in simulation."""
    name = "cgda_planner"
    period = 0.1

    @classmethod
    def add_arguments(cls, parser: argparse.ArgumentParser) -> None:
        parser.add_argument("--library", type=Path, default=Path("library"), help="action library folder")
        parser.add_argument("--runs", type=Path, default=Path("runs"), help="where run folders are written")
        parser.add_argument("--scene", default="paint_wall", help="the simulator's scene (for the wall geometry)")
        parser.add_argument("--robot", default="teo")
        parser.add_argument("--resume", action="store_true", help="finish the newest unfinished run at start")
        g = parser.add_argument_group("one experiment from the command line")
        g.add_argument("--demos", choices=["clean", "paint"], help="write scripted demonstrations, learn them")
        g.add_argument("--centre", type=float, nargs=3, default=[300.0, 100.0, 150.0],
                       help="CLEAN circle centre (mm, root frame)")
        g.add_argument("--order", type=int, nargs="+", help="PAINT: the squares in the demonstrated order")
        g.add_argument("--learn", nargs="+", metavar="NAME FILE", help="learn NAME from files/folders at start")
        g.add_argument("--execute", metavar="ACTION", help="execute ACTION at start")
        g.add_argument("--set", nargs="*", default=[], metavar="OPTION=VALUE",
                       help="execute options, e.g. strategy=iet joints=[0,1,3] options={\"popsize\":8}")
        g.add_argument("--exit", action="store_true", help="stop when the job ends; exit code 0 on success, "
                                                          "3 when the criterion is not met, 1 on failure")

    def configure(self, args: argparse.Namespace) -> None:
        self.library = ActionLibrary(args.library)
        self.runs = args.runs
        self.robot = load_robot(args.robot)
        self.wall = load_scene(args.scene).wall
        self._job: Job | None = None
        self._thread: threading.Thread | None = None
        self._lock = threading.Lock()
        self._progress = self.node.publisher(PROGRESS_KEY, PlannerProgress)
        v = self.vocabulary
        v.add("learn", self.learn, help="DMF + generalization of demonstration files/folders into the library",
              args="NAME FILE…", timeout=60.0)
        v.add("recognize", self.recognize, help="rank the library's actions against a demonstration", args="FILE",
              read=True)
        v.add("actions", self.library.names, help="actions in the library", read=True)
        v.add("execute", self.execute, help="evolve ACTION in simulation and perform it; options: --strategy "
              "full|individual|iet --optimizer ga|cmaes --arm A --joints (…) --seed N --points N --epsilon E "
              "--perform true|false --segment S", args="ACTION [--option value]…")
        v.add("job", self.job_status, help="the current (or last) job", read=True)
        v.add("cancel", self.cancel, help="stop the running job (its checkpoint stays)")
        self.node.serve(RPC_KEY, self.vocabulary)
        if args.demos:
            self._learn_demos(args)
        if args.learn:
            self.learn(*args.learn)
        if args.execute:
            fields = dict(self._option(item) for item in args.set)
            self._start(ExecuteRequest.parse({"action": args.execute, **fields}))
        elif args.resume and (unfinished := RunFolder.unfinished(self.runs)):
            folder = unfinished[-1]
            self._start(ExecuteRequest.parse(folder.request()), folder)

    @staticmethod
    def _option(item: str) -> tuple[str, Any]:
        name, sep, text = item.partition("=")
        if not sep:
            raise ValueError(f"--set {item!r}: expected OPTION=VALUE")
        try:
            return name.replace("-", "_"), json.loads(text)
        except json.JSONDecodeError:
            return name.replace("-", "_"), text          # a bare word, e.g. strategy=iet

    def _learn_demos(self, args: argparse.Namespace) -> None:
        folder = self.runs / f"demonstrations-{args.demos}"
        if args.demos == "clean":
            files = demonstrations.clean(folder, args.centre)
        else:
            if self.wall is None:
                raise ValueError(f"--demos paint needs a scene with a paint wall; {args.scene} has none")
            order = args.order or list(range(self.wall.rows * self.wall.cols))
            files = demonstrations.paint(folder, self.wall, order)
        self.log.info("%d scripted %s demonstrations in %s", len(files), args.demos, folder)
        self.learn(args.demos.upper(), *map(str, files))

    # -- RPC ---------------------------------------------------------------------------------------
    def learn(self, name: Any, *sources: Any) -> dict[str, Any]:
        if not sources:
            raise RpcError("usage: learn NAME FILE… (files or folders of demonstrations)")
        files = demonstration_files(list(sources))
        try:
            demos = read_demonstrations(files)
            selector = DemonstrationSelector() if len(demos) >= 3 else None
            feature_selector = FeatureSelector() if len(demos.feature_names) > 3 and len(demos) >= 3 else None
            model, _ = learn(demos, str(name), selector, feature_selector, Generalizer())
            path = self.library.save(model)
        except (DataError, LibraryError, ValueError) as exc:
            raise RpcError(f"learn {name}: {exc}") from None
        p = model.provenance
        self.log.info("learned %s from %d demonstrations (%d discarded) -> %s", name, len(p.demonstrations),
                      len(p.discarded_demonstrations), path)
        return {"action": model.name, "file": str(path), "features": list(model.feature_names),
                "points": len(model.times), "kept": list(p.demonstrations),
                "discarded": [s for s, _ in p.discarded_demonstrations]}

    def recognize(self, file: Any) -> list[dict[str, Any]]:
        try:
            models = self.library.load_all()
            query = read_demonstration(str(file))
            return [{"action": r.action, "cost": r.cost} for r in rank(query, models)]
        except (DataError, LibraryError, ValueError) as exc:
            raise RpcError(f"recognize {file}: {exc}") from None

    def execute(self, action: Any, *options: Any) -> dict[str, str]:
        try:
            request = ExecuteRequest.from_words(action, list(options))
        except RequestError as exc:
            raise RpcError(str(exc)) from None
        job = self._start(request)
        return {"job": job.folder.path.name, "run": str(job.folder.path)}

    def job_status(self) -> dict[str, Any]:
        job = self._job
        if job is None:
            return {"state": "idle"}
        return {"job": job.folder.path.name, "run": str(job.folder.path), "action": job.request.action,
                **vars(job.state)}

    def cancel(self) -> str:
        job = self._job
        if job is None or job.state.state not in ("running", "performing"):
            raise RpcError("no job is running")
        job.cancel.set()
        return "cancelling"

    # -- jobs --------------------------------------------------------------------------------------
    def _checked(self, request: ExecuteRequest) -> ExecuteRequest:
        """Refuses a request that cannot run, naming why, before any folder or thread exists."""
        try:
            if not self.library.names():
                raise RpcError(f"execute {request.action}: the action library {self.library.directory} is empty; "
                               f"learn an action first")
            model = self.library.load(request.action)
            part = self.robot.part(request.arm)
        except KeyError as exc:
            raise RpcError(f"execute: --arm {request.arm!r}: {exc.args[0]}") from None
        except LibraryError as exc:
            raise RpcError(f"execute: {exc}") from None
        try:
            request.check_against(part)
            FeatureMap(model.feature_names, self.wall)
        except (RequestError, FeatureError) as exc:
            raise RpcError(str(exc) if isinstance(exc, RequestError) else f"execute {request.action}: {exc}") from None
        return request

    def _start(self, request: ExecuteRequest, folder: RunFolder | None = None) -> Job:
        request = self._checked(request)
        with self._lock:
            if self._thread is not None and self._thread.is_alive():
                raise RpcError(f"a job is running ({self._job.folder.path.name}); cancel it first")
            if folder is None:       # the same request left unfinished by an earlier planner: carry on
                folder = next((f for f in reversed(RunFolder.unfinished(self.runs))
                               if self._same(f, request)), None) or RunFolder.create(self.runs, request.model_dump())
            job = Job(self.node, folder, request, self.library.load(request.action), self.robot.part(request.arm),
                      self.wall, self.prefix, on_progress=self._publish)
            self._job = job
            self._thread = threading.Thread(target=self._run_job, args=(job,), name="job", daemon=True)
            self._thread.start()
        self.log.info("job %s: %s by %s/%s on %s joints %s, seed %d", folder.path.name, request.action,
                      request.strategy, request.optimizer, request.arm, list(request.joints), request.seed)
        return job

    @staticmethod
    def _same(folder: RunFolder, request: ExecuteRequest) -> bool:
        try:
            return ExecuteRequest.parse(folder.request()) == request
        except (RunFolderError, RequestError):
            return False

    def _run_job(self, job: Job) -> None:
        state = job.run()
        log = self.log.info if state.state == "done" else self.log.error
        log("job %s %s: %s", job.folder.path.name, state.state, state.text)
        if self.args.exit:
            self.exit_code = state.exit_code if state.exit_code is not None else EXIT_FAILED
            self.stop()

    def _publish(self, state: JobState) -> None:
        job = self._job
        if job is None:
            return
        r = job.request
        self._progress.put(PlannerProgress(
            job=job.folder.path.name, action=r.action, strategy=r.strategy, optimizer=r.optimizer,
            state=state.state, point=state.point, points=state.points, generation=state.generation,
            evaluations=state.evaluations, best_fitness=float(state.best_fitness), text=state.text,
            run=str(job.folder.path.resolve()), exit_code=state.exit_code, stamp=time.time()))

    def status(self) -> dict[str, Any]:
        return {"library": str(self.library.directory), "actions": self.library.names(), "job": self.job_status()}

    def interrupt(self) -> None:
        if self._job is not None:
            self._job.cancel.set()

    def close(self) -> None:
        if self._thread is not None:
            self._thread.join(timeout=5.0)
