"""The CGDA planner module: an action library on disk; learn, recognize and execute jobs.

    python -m modules.cgda_planner --library library --runs runs
    python -m modules.cgda_planner --demos paint --execute PAINT --set strategy=iet --exit   # one experiment
    python -m modules.cgda_planner --demos paint --features painted --execute PAINT --exit  # the thesis's feature
    python -m modules.cgda_planner --demos clean --execute CLEAN --set metric=dtw \
        --jobs "strategy=full" "strategy=individual" --exit                              # several, in sequence

Keys: `cgda/planner/rpc` (and `<name>/rpc`): `learn NAME FILE…`, `recognize FILE`, `actions`,
`execute ACTION [--strategy full|individual|iet] [--optimizer ga|ga-lab|ga-batched|cmaes] [--arm A] [--joints (…)]
[--seed N] …`, `job`, `cancel`; `cgda/planner/progress` (PlannerProgress, after every optimizer
batch). One job runs at a time, on a worker thread; the checkpoint in its run folder is rewritten
after every point, so a planner restarted with `--resume` (or asked the same `execute` again)
carries on from the last decided point.

`--jobs` runs several executions in sequence, each `--set` plus its own OPTION=VALUE words (and
`features=…`: the scripted demonstrations of that job's action record these features), each in its
own run folder with one line of result in the log; with `--exit` the exit code is 0 when every job
met its criterion. The flags that size a run (`--points`, `--seed`, `--max-evaluations`, `--no-perform`,
`--repetitions`) override `--set` and `--jobs`, so a reduced copy of an app changes them alone.
"""
from __future__ import annotations

import argparse
import json
import os
import shlex
import threading
import time
from pathlib import Path
from typing import Any, get_args


from shared.bus import RpcError
from shared.cgda import data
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
from .job import EXIT_FAILED, EXIT_NOT_MET, EXIT_OK, ExecuteRequest, Job, JobState, RequestError, summary_exit_code
from .report import RunFolder, RunFolderError

def demonstration_files(sources: list[Any]) -> list[Path]:
    """Files given one by one or as folders, as `cgda learn` reads them: a recorded folder gives
    its data.log files (one per demonstration), another folder its *.csv / *.log / *.txt."""
    try:
        return data.demonstration_files([str(s) for s in sources])
    except DataError as exc:
        raise RpcError(str(exc)) from None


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
        g.add_argument("--demos", choices=sorted(demonstrations.RECORDED), help="write scripted demonstrations, "
                                                                                "learn them")
        g.add_argument("--centre", type=float, nargs=3, default=[300.0, 100.0, 150.0],
                       help="CLEAN circle centre (mm, root frame)")
        g.add_argument("--order", type=int, nargs="+", help="PAINT: the squares in the demonstrated order")
        g.add_argument("--features", nargs="+", metavar="F", help=(
            "the features the scripted demonstrations record (default all: X Y Z; painted painted_Y painted_Z); "
            "PAINT with `painted` alone is the thesis's, judged by the number of squares painted"))
        g.add_argument("--repetitions", type=int, help="correct scripted demonstrations (default CLEAN 6, PAINT 5), "
                                                      "plus one wrong")
        g.add_argument("--learn", nargs="+", metavar="NAME FILE", help="learn NAME from files/folders at start")
        g.add_argument("--execute", metavar="ACTION", help="execute ACTION at start")
        g.add_argument("--set", nargs="*", default=[], metavar="OPTION=VALUE",
                       help="execute options, e.g. strategy=iet joints=[0,1,3] options={\"popsize\":8}")
        g.add_argument("--jobs", nargs="+", default=[], metavar="'OPTION=VALUE …'", help=(
            "execute ACTION once per item, in sequence, each --set plus the item's options "
            "(e.g. 'strategy=full' 'strategy=individual optimizer=cmaes'; features=painted relearns the action)"))
        g.add_argument("--points", type=int, help="points of the generalized trajectory (sizes every job)")
        g.add_argument("--seed", type=int, help="the evolutions' seed (sets every job's)")
        g.add_argument("--max-evaluations", type=int, help="the optimizer's evaluation budget per evolution")
        g.add_argument("--no-perform", action="store_true", help="evolve only; do not stream the winner to the "
                                                                 "dynamic simulation")
        g.add_argument("--exit", action="store_true", help="stop when the jobs end; exit code 0 when every job met "
                                                          "its criterion, 3 when one did not, 1 on a failure")

    def configure(self, args: argparse.Namespace) -> None:
        self.library = ActionLibrary(args.library)
        self.runs = args.runs
        self.robot = load_robot(args.robot)
        self.wall = load_scene(args.scene).wall
        self._job: Job | None = None
        self._thread: threading.Thread | None = None
        self._lock = threading.Lock()
        self._queue: list[ExecuteRequest] = []             # the start's jobs still to run
        self._ended: list[JobState] = []                   # jobs ended since the start
        self._total = 0
        self._progress = self.node.publisher(PROGRESS_KEY, PlannerProgress)
        v = self.vocabulary
        v.add("learn", self.learn, help="DMF + generalization of demonstration files/folders into the library",
              args="NAME FILE…", timeout=60.0)
        v.add("recognize", self.recognize, help="rank the library's actions against a demonstration", args="FILE",
              read=True)
        v.add("actions", self.library.names, help="actions in the library", read=True)
        optimizers = "|".join(get_args(ExecuteRequest.model_fields["optimizer"].annotation))
        v.add("execute", self.execute, help="evolve ACTION in simulation and perform it; options: --strategy "
              f"full|individual|iet --optimizer {optimizers} --arm A --joints (…) --seed N --points N --epsilon E "
              "--metric euclidean|dtw --perform true|false --segment S", args="ACTION [--option value]…")
        v.add("job", self.job_status, help="the current (or last) job", read=True)
        v.add("cancel", self.cancel, help="stop the running job (its checkpoint stays)")
        self.node.serve(RPC_KEY, self.vocabulary)
        if args.features and not args.demos:
            raise ValueError("--features chooses what the scripted demonstrations (--demos) record; give --demos")
        if args.jobs and not args.execute:
            raise ValueError("--jobs are executions of --execute ACTION; give --execute")
        if args.demos:
            self._learn_demos(args)
        if args.learn:
            self.learn(*args.learn)
        if args.execute:
            jobs = self.jobs(args)
            for request, features in jobs:
                if features is not None:
                    self._learn_demos(args, features, request.action)
            self._queue = [self._checked(request) for request, _ in jobs]
            self._total = len(self._queue)
            self._ended = self._ended_before_restart()
            if self._queue:
                self._start(self._queue.pop(0))
            else:
                self._end_if_done()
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

    @classmethod
    def jobs(cls, args: argparse.Namespace) -> list[tuple[ExecuteRequest, list[str] | None]]:
        """The start's jobs: `--set` plus each `--jobs` item, then the sizing flags; beside each, the
        features to learn its action with from scripted demonstrations (None: as already learned)."""
        base = dict(cls._option(item) for item in args.set)
        everything = list(demonstrations.RECORDED[args.demos]) if args.demos else None
        learned = {args.demos.upper(): args.features or everything} if args.demos else {}
        jobs = []
        for k, text in enumerate(args.jobs or [""], 1):
            where = f"--jobs item {k} ({text!r})" if args.jobs else "--set"
            fields = {"action": args.execute, **base, **dict(cls._option(w) for w in shlex.split(text))}
            features = fields.pop("features", None)
            if features is not None:
                features = features.split(",") if isinstance(features, str) else list(features)
                if not args.demos:
                    raise ValueError(f"{where}: features=… needs scripted demonstrations (--demos)")
                action = fields["action"]
                if action not in learned:
                    learned[action] = features                 # this job learns it
                elif learned[action] != features:
                    raise ValueError(f"{where}: {action} is learned with features {learned[action]}; "
                                     f"give this job its own action=NAME")
                else:
                    features = None                            # learned already, with these features
            if args.points is not None:
                fields["points"] = args.points
            if args.seed is not None:
                fields["seed"] = args.seed
            if args.max_evaluations is not None and isinstance(options := fields.get("options", {}), dict):
                fields["options"] = {**options, "max_evaluations": args.max_evaluations}
            if args.no_perform:
                fields["perform"] = False
            try:
                jobs.append((ExecuteRequest.parse(fields), features))
            except RequestError as exc:
                raise RequestError(f"{where}: {exc}") from None
        return jobs

    def _learn_demos(self, args: argparse.Namespace, features: list[str] | None = None,
                     name: str | None = None) -> None:
        """Scripted demonstrations of `--demos` recording `features` (default `--features`), learned as
        `name` (default the action's, e.g. PAINT)."""
        features = args.features if features is None else features
        folder = self.runs / "-".join(["demonstrations", args.demos, *(features or [])])
        reps = {} if args.repetitions is None else {"repetitions": args.repetitions}
        if args.demos == "clean":
            files = demonstrations.clean(folder, args.centre, features=features, **reps)
        else:
            if self.wall is None:
                raise ValueError(f"--demos paint needs a scene with a paint wall; {args.scene} has none")
            order = args.order or list(range(self.wall.rows * self.wall.cols))
            files = demonstrations.paint(folder, self.wall, order, features=features, **reps)
        self.log.info("%d scripted %s demonstrations in %s", len(files), args.demos, folder)
        self.learn(name or args.demos.upper(), *map(str, files))

    # -- RPC ---------------------------------------------------------------------------------------
    def learn(self, name: Any, *sources: Any) -> dict[str, Any]:
        if not sources:
            raise RpcError("usage: learn NAME FILE… (files or folders of demonstrations)")
        files = demonstration_files(list(sources))
        try:
            demos = read_demonstrations(files)
            # DMF as `cgda learn` runs it: `dmf.select` skips what cannot work on these demos
            model, selection = learn(demos, str(name), DemonstrationSelector(), FeatureSelector(), Generalizer())
            path = self.library.save(model)
        except (DataError, LibraryError, ValueError) as exc:
            raise RpcError(f"learn {name}: {exc}") from None
        p = model.provenance
        ds, fs = selection.demonstrations, selection.features
        kept_back = ([demos.sources[i] for i in ds.kept_back_] if ds else []) + (list(fs.kept_back_) if fs else [])
        for note in [*selection.skipped, *(f"{k} kept back: DMF's filter discards it, but too few would remain" for k in kept_back)]:
            self.log.warning("learn %s: %s", name, note)
        self.log.info("learned %s from %d demonstrations (%d discarded) -> %s", name, len(p.demonstrations),
                      len(p.discarded_demonstrations), path)
        return {"action": model.name, "file": str(path), "features": list(model.feature_names),
                "points": len(model.times), "kept": list(p.demonstrations),
                "discarded": [s for s, _ in p.discarded_demonstrations],
                "skipped": list(selection.skipped), "kept_back": kept_back}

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

    def _ended_before_restart(self) -> list[JobState]:
        """After a restart by the supervisor (same `CGDA_APP`, the run folder's app file): the start's jobs
        that already wrote their summary in this app run are taken off the queue with their exit codes,
        so the restarted planner carries on with the next one (the unfinished one resumes from its
        checkpoint) and ends with the code the whole sequence gives. Without a supervisor, none."""
        app = os.environ.get("CGDA_APP")
        if app is None:
            return []
        finished = []
        for summary_file in sorted(self.runs.glob("*/summary.json"), key=lambda p: p.stat().st_mtime):
            try:
                summary = json.loads(summary_file.read_text())
            except (OSError, json.JSONDecodeError):
                continue
            if isinstance(summary, dict) and summary.get("provenance", {}).get("app") == app:
                finished.append((RunFolder(summary_file.parent), summary))
        ended = []
        for folder, summary in finished:
            request = next((r for r in self._queue if self._same(folder, r)), None)
            if request is not None:
                self._queue.remove(request)
                code = summary_exit_code(summary)
                ended.append(JobState(state="done", point=summary["points"], points=summary["points"],
                                      evaluations=summary["evaluations"], exit_code=code,
                                      text=f"ended before this planner's restart, exit code {code}"))
                self.log.info("job %s ended before this planner's restart (exit code %d): not run again",
                              folder.path.name, code)
        return ended

    @staticmethod
    def _same(folder: RunFolder, request: ExecuteRequest) -> bool:
        try:
            return ExecuteRequest.parse(folder.request()) == request
        except (RunFolderError, RequestError):
            return False

    def _run_job(self, job: Job) -> None:
        state = job.run()
        with self._lock:
            self._ended.append(state)
            ended = len(self._ended)
        log = self.log.info if state.state == "done" else self.log.error
        of = f" ({ended} of {self._total})" if self._total > 1 else ""
        log("job %s%s %s: %s", job.folder.path.name, of, state.state, state.text)
        self._end_if_done()

    def _end_if_done(self) -> None:
        """With `--exit`, once no job is left: the exit code of every job that ended, and stop."""
        with self._lock:
            ended, more = list(self._ended), bool(self._queue)
        if self.args.exit and not more:
            codes = [EXIT_FAILED if s.exit_code is None else s.exit_code for s in ended]
            self.exit_code = (EXIT_OK if all(c == EXIT_OK for c in codes)
                              else EXIT_NOT_MET if all(c in (EXIT_OK, EXIT_NOT_MET) for c in codes) else EXIT_FAILED)
            if len(ended) > 1:
                self.log.info("%d of %d jobs met their criterion; exit code %d",
                              codes.count(EXIT_OK), len(ended), self.exit_code)
            self.stop()

    def update(self) -> None:
        """Starts the next of the start's jobs once the previous one has ended."""
        with self._lock:
            idle = self._thread is None or not self._thread.is_alive()
            request = self._queue.pop(0) if idle and self._queue else None
        if request is None:
            return
        try:
            self._start(request)
        except RpcError as exc:          # a job asked over RPC took the slot first: try again later
            self.log.warning("next job waits: %s", exc)
            with self._lock:
                self._queue.insert(0, request)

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
        return {"library": str(self.library.directory), "actions": self.library.names(), "job": self.job_status(),
                "queued": len(self._queue)}

    def interrupt(self) -> None:
        if self._job is not None:
            self._job.cancel.set()

    def close(self) -> None:
        if self._thread is not None:
            self._thread.join(timeout=5.0)
