"""One execution job: evolve the winner in simulation, checkpoint every point, perform it, report.

`ExecuteRequest` is what `execute ACTION --strategy … --optimizer … --arm … --joints … --seed …`
asks, validated before anything runs. `Job.run()` is the whole job on the calling thread; the
planner runs it on a worker thread and reads `job.progress` / publishes what `on_progress` gets.
"""
from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
import psutil
from pydantic import BaseModel, ConfigDict, Field, ValidationError, ValidationInfo, field_validator

from shared.scene import WallSpec
from shared.bus import Node
from shared.cgda.execution import STRATEGIES, Execution, ExecutionResult, Progress, travel
from shared.cgda.generalization import GeneralizedAction
from shared.robot.model import Part

from . import report
from .features import FeatureMap
from .performance import Performance, PerformanceError, Performer
from .rollouts import SimRollouts

EXIT_OK, EXIT_FAILED, EXIT_NOT_MET = 0, 1, 3


def summary_exit_code(summary: dict[str, Any]) -> int:
    """A finished job's exit code, read from its summary: failed performing, criterion met or not."""
    if "performance_error" in summary:
        return EXIT_FAILED
    return EXIT_OK if summary["success"] else EXIT_NOT_MET


class RequestError(ValueError):
    """An `execute` request that cannot run; the message names the option."""


class Cancelled(Exception):
    """Raised from the progress callback to stop an evolution mid-point."""


class ExecuteRequest(BaseModel):
    """What to execute and how; the defaults are the thesis's (Algorithm 1, ε = 20 mm)."""
    model_config = ConfigDict(extra="forbid", frozen=True)
    action: str
    strategy: Literal["full", "individual", "iet"] = "iet"
    optimizer: Literal["ga", "ga-lab", "ga-batched", "cmaes"] = "cmaes"
    arm: str = "rightArm"
    joints: tuple[int, ...] = (0, 1, 3)
    seed: int = 0
    points: int | None = Field(None, ge=2, description="points of the generalized trajectory; None: its interval points")
    metric: Literal["euclidean", "dtw"] = "euclidean"
    epsilon: float = Field(20.0, ge=0, allow_inf_nan=False, description="the evolution's ε stop")
    tolerance: float | None = Field(None, gt=0, allow_inf_nan=False,
                                    description="spatial success: every point within this (default ε)")
    options: dict[str, float | int | None] = Field(default_factory=dict, description="optimizer options")
    substeps: int = Field(20, ge=1, le=1000, description=(
        "rollout samples per segment: at 10, a large move's brush could pass a square between samples "
        "(PAINT: 0 → 4 → 1 performed, 0 → 1 simulated)"))
    perform: bool = True
    segment: float = Field(1.0, gt=0, le=30, description="seconds per point when performing")
    warm_start: bool = Field(False, description=(
        "beyond the thesis: search each point from the previous one and, within ε, prefer the nearest "
        "(shorter searches and paths); individual and iet only"))

    @field_validator("joints")
    @classmethod
    def _distinct(cls, v: tuple[int, ...]) -> tuple[int, ...]:
        if not v or len(set(v)) != len(v):
            raise ValueError(f"joints must be distinct indices, got {list(v)}")
        return v

    @classmethod
    def from_words(cls, action: Any, words: list[Any]) -> ExecuteRequest:
        """`execute ACTION --strategy iet --joints (0 1 3) --seed 2 …` → a validated request."""
        fields: dict[str, Any] = {"action": str(action)}
        if len(words) % 2:
            raise RequestError(f"options come in pairs --name value, got {words}")
        for flag, value in zip(words[::2], words[1::2]):
            name = str(flag).removeprefix("--").replace("-", "_")
            if not str(flag).startswith("--") or name not in cls.model_fields or name == "action":
                raise RequestError(f"unknown option {flag!r}; options: "
                                   f"{', '.join('--' + n for n in cls.model_fields if n != 'action')}")
            fields[name] = value
        return cls.parse(fields)

    @classmethod
    def parse(cls, fields: dict[str, Any]) -> ExecuteRequest:
        try:
            return cls.model_validate(fields)
        except ValidationError as e:
            first = e.errors()[0]
            where = ".".join(str(x) for x in first["loc"])
            raise RequestError(f"execute: --{where}: {first['msg']} (got {first.get('input')!r})") from None

    @field_validator("warm_start")
    @classmethod
    def _warm_start_per_point(cls, v: bool, info: ValidationInfo) -> bool:
        if v and info.data.get("strategy") == "full":
            raise ValueError("warm_start searches point by point: use it with strategy individual or iet")
        return v

    def check_against(self, part: Part) -> None:
        bad = [j for j in self.joints if not 0 <= j < part.dof]
        if bad:
            raise RequestError(f"execute: joints {bad} are out of range for {self.arm}, which has joints "
                               f"0..{part.dof - 1} ({', '.join(part.joint_names)})")
        if self.strategy not in STRATEGIES:
            raise RequestError(f"execute: unknown strategy {self.strategy!r}")


@dataclass
class JobState:
    """What `status` and the progress key report."""
    state: str = "running"          # running, performing, done, failed, cancelled
    point: int = 0
    points: int = 0
    generation: int = 0
    evaluations: int = 0
    best_fitness: float = float("nan")
    text: str = ""
    exit_code: int | None = None


@dataclass
class Job:
    """An execution in its run folder; `run()` blocks until it ends (or `cancel` is set)."""
    node: Node
    folder: report.RunFolder
    request: ExecuteRequest
    model: GeneralizedAction
    part: Part
    wall: WallSpec | None
    prefix: str = "teoSim"
    on_progress: Callable[[JobState], None] = lambda state: None
    cancel: threading.Event = field(default_factory=threading.Event)
    state: JobState = field(default_factory=JobState)

    def target(self) -> np.ndarray:
        r = self.request
        return self.model.points if r.points is None else self.model.sample(r.points)

    def run(self) -> JobState:
        try:
            self._run()
        except Cancelled:
            self._set(state="cancelled", text="cancelled; the checkpoint keeps the points decided so far")
        except Exception as exc:
            self._set(state="failed", text=f"{type(exc).__name__}: {exc}", exit_code=EXIT_FAILED)
        return self.state

    def _set(self, **changes: Any) -> None:
        for k, v in changes.items():
            setattr(self.state, k, v)
        self.on_progress(self.state)

    def _progress(self, p: Progress) -> None:
        if self.cancel.is_set():
            raise Cancelled()
        # a text of its own, so "point k/N decided" is said once, when the checkpoint holds point k
        self._set(point=p.point, points=p.points, generation=p.generation, evaluations=p.evaluations,
                  best_fitness=p.best_fitness,
                  text="evolving" if self.request.strategy == "full" else f"evolving point {p.point + 1}/{p.points}")

    def _run(self) -> None:
        r, t0, t_started = self.request, time.perf_counter(), time.time()
        target = self.target()
        features = FeatureMap(self.model.feature_names, self.wall)
        start = np.zeros(self.part.dof)                     # the scene's reset pose
        bounds = np.column_stack([self.part.lower[list(r.joints)], self.part.upper[list(r.joints)]])
        evaluate = SimRollouts(self.node, r.arm, r.joints, start, features, self.prefix, r.substeps)
        execution = Execution(evaluate, bounds, strategy=r.strategy, optimizer=r.optimizer,
                              optimizer_options=r.options, metric=r.metric, epsilon=r.epsilon,
                              start=start[list(r.joints)], warm_start=r.warm_start)
        steps = self.folder.load_steps()
        resumed_from = sum(len(s.joints) for s in steps)
        self._set(points=len(target), point=resumed_from, evaluations=sum(s.evaluations for s in steps),
                  text=f"resuming at point {resumed_from + 1}" if steps else "evolving")
        for step in execution.steps(target, r.seed, done=steps, progress=self._progress):
            steps.append(step)
            self.folder.save_steps(steps)
            self._set(point=step.stop, text=f"point {step.stop}/{len(target)} decided, error "
                                            f"{step.errors.max():.3g}")
        result = ExecutionResult(r.strategy, tuple(steps))
        evolution_s = time.perf_counter() - t0
        asked = evaluate.rollouts
        # the winner as one whole trajectory, as the robot will move through it
        simulated = evaluate(result.joints[None])[0]
        simulated_order = evaluate.last_orders[0]
        performance, performance_error = None, None
        t_perform = time.perf_counter()
        if r.perform:
            self._set(state="performing", text="performing the winner through the controller manager")
            performer = Performer(self.node, r.arm, list(r.joints), self.part.lower, self.part.upper,
                                  np.array([j.max_velocity for j in self.part.joints]), features, self.prefix,
                                  segment=r.segment)
            try:
                performance = performer.perform(start, result.joints, self.cancel)
            except PerformanceError as exc:     # the evolution's results are still worth a report
                if self.cancel.is_set():
                    raise Cancelled() from None
                performance_error = f"{type(exc).__name__}: {exc}"
        performing_s = time.perf_counter() - t_perform
        summary = summarize(r, self.model, target, features, result, simulated, simulated_order, performance,
                            resumed_from, evolution_s, time.perf_counter() - t0, sorted(evaluate.workers),
                            performance_error)
        summary["travel"] = {"simulated": travel(start[list(r.joints)], result.joints)}
        if performance is not None:
            summary["travel"]["performed"] = travel(start[list(r.joints)], performance.joints[:, list(r.joints)])
        summary["accounting"] = {
            "evaluations_asked": result.evaluations,
            "evaluations_asked_this_run": asked,
            "rollouts_this_run": evaluate.rollouts,
            "distinct_trajectories_this_run": len(evaluate.distinct),
            "seconds": {"process_start_to_job": t_started - psutil.Process().create_time(),
                        "evolution": evolution_s, "performing": performing_s},
            "note": ("evaluations_asked: what the optimizers asked for over every point, resumed ones included; "
                     "the _this_run counts are this process's rollouts (the extra one simulates the whole "
                     "winner) and how many of them were distinct joint trajectories; process_start_to_job "
                     "includes imports and, with spawn: early, the wait for the module's needs"),
        }
        summary["provenance"] = report.provenance(r.seed)
        self.folder.write_summary(summary)          # first: a failing plot loses no figure
        t_plot = time.perf_counter()
        plot(self.folder.path, self.model, target, result, simulated, performance, summary["time_per_point"],
             start[list(r.joints)], r.joints)
        summary["accounting"]["seconds"]["plots"] = time.perf_counter() - t_plot
        self.folder.write_summary(summary)
        if performance_error is not None:
            self._set(state="failed", exit_code=EXIT_FAILED, text=f"{performance_error}; the evolution's report is "
                                                                  f"in {self.folder.path.resolve()}")
            return
        self._set(state="done", exit_code=summary_exit_code(summary),
                  text=f"{'success' if summary['success'] else 'criterion not met'}: {summary['criterion']} "
                       f"({summary['evaluations']} evaluations, max error {summary['max_error']:.3g}); "
                       f"report in {self.folder.path.resolve()}")


def _errors(a: np.ndarray, b: np.ndarray) -> list[float]:
    return np.linalg.norm(a - b, axis=1).tolist()


def _by_feature(a: np.ndarray, b: np.ndarray, names: tuple[str, ...]) -> dict[str, float]:
    """The largest |a − b| of each feature over the points: which feature an error lies in (7.3.1's Z)."""
    return dict(zip(names, np.abs(a - b).max(axis=0).tolist()))


def _nullable(values: np.ndarray) -> list:
    """Nested lists for JSON with None where the camera saw nothing (NaN)."""
    return np.where(np.isnan(values), None, values).tolist()


def camera_summary(camera: np.ndarray, target: np.ndarray, performed: np.ndarray, names: list[str]) -> dict[str, Any]:
    """The camera's measurement against the generalized trajectory and against the dynamic
    simulation's own features at the same instants (the camera's measurement error).
    A point where the camera missed a feature has no error (None) and counts in `camera_missed`."""
    missed = np.isnan(camera)
    gap = np.abs(camera - performed)
    seen = ~missed.all(axis=0)
    by_feature = np.full(len(names), np.nan)
    by_feature[seen] = np.nanmax(gap[:, seen], axis=0)
    out = {"camera": _nullable(camera), "camera_missed": int(missed.any(axis=1).sum()),
           "camera_error": _nullable(np.linalg.norm(camera - target, axis=1)),
           "camera_measurement_error": _nullable(np.linalg.norm(gap, axis=1)),
           "camera_measurement_max_by_feature": dict(zip(names, _nullable(by_feature)))}
    for key in ("camera_error", "camera_measurement_error"):
        known = [e for e in out[key] if e is not None]
        out[key.replace("_error", "_max_error")] = max(known) if known else None
    return out


def summarize(r: ExecuteRequest, model: GeneralizedAction, target: np.ndarray, features: FeatureMap,
              result: ExecutionResult, simulated: np.ndarray, simulated_order: list[int],
              performance: Performance | None, resumed_from: int, evolution_s: float, wall_s: float,
              workers: list[str], performance_error: str | None = None) -> dict[str, Any]:
    """The JSON summary, with the success criterion of the action's features (`FeatureMap.goal`).

    Spatial actions (X Y Z): every point within the tolerance (default ε), for the simulated winner and
    the performance (failed when performing failed: `performance_error`). Wall actions: as many squares as the generalized trajectory paints (% only, the
    thesis's PAINT), or those squares in its order (% and centroid). `time_per_point`: Fig. 7.14's
    seconds and evaluations per point with their linear fits, beside the lab's for PAINT by IET.
    """
    tolerance = r.epsilon if r.tolerance is None else r.tolerance
    out: dict[str, Any] = {
        "action": r.action, "request": r.model_dump(), "strategy": r.strategy, "optimizer": r.optimizer,
        "metric": r.metric, "epsilon": r.epsilon, "tolerance": tolerance,
        "seed": r.seed, "arm": r.arm, "joints": list(r.joints), "features": list(features.names),
        "points": len(target), "evaluations": result.evaluations, "generations": sum(s.generations for s in result.steps),
        "evolution_seconds": evolution_s, "wall_seconds": wall_s, "resumed_from_point": resumed_from,
        "rollout_workers": workers,
        "generalized": target.tolist(), "winner_joints": result.joints.tolist(),
        "simulated": simulated.tolist(), "simulated_error": _errors(simulated, target),
        "per_point": [{"point": s.start + k + 1, "error": float(s.errors[k]), "evaluations": s.evaluations,
                       "seconds": s.seconds} for s in result.steps for k in range(len(s.joints))],
        "time_per_point": time_per_point(r, features, result),
    }
    out["max_error"] = max(out["simulated_error"])
    out["simulated_max_error_by_feature"] = _by_feature(simulated, target, features.names)
    checks = {"simulated": (simulated, simulated_order)}
    if performance is not None:
        out["performed"] = performance.measured.tolist()
        out["performed_error"] = _errors(performance.measured, target)
        out["performed_max_error"] = max(out["performed_error"])
        out["performed_max_error_by_feature"] = _by_feature(performance.measured, target, features.names)
        out["performed_joints"] = performance.joints.tolist()
        out["camera"] = None
        if performance.camera is not None:
            out.update(camera_summary(performance.camera, target, performance.measured, list(features.names)))
        checks["performed"] = (performance.measured, performance.order)
    goal = features.goal(target)
    if goal is not None:
        out["squares"] = features.squares
        out["demonstrated_squares"] = goal.count
        out["demonstrated_order"] = goal.order
        out["squares_painted"] = {k: len(order) for k, (_, order) in checks.items()}
        out["order_painted"] = {k: order for k, (_, order) in checks.items()}
        ok = {k: goal.met(order) for k, (_, order) in checks.items()}
        out["criterion"] = goal.criterion
    else:
        ok = {k: bool(np.all(np.linalg.norm(f - target, axis=1) < tolerance)) for k, (f, _) in checks.items()}
        out["criterion"] = f"every point within {tolerance:g} {model.features[0].unit}".rstrip()
    if performance_error is not None:
        out["performance_error"] = performance_error
        ok["performed"] = False
    out["success_by"] = ok
    out["success"] = all(ok.values())
    return out


def time_per_point(r: ExecuteRequest, features: FeatureMap, result: ExecutionResult) -> dict[str, Any] | None:
    """Fig. 7.14's figures of this run (`report.point_growth`), with the lab's curve for PAINT by IET."""
    lab = report.LAB_PAINT_IET_CUMULATIVE_EVALUATIONS if "painted" in features.keys and r.strategy == "iet" else None
    return report.point_growth(result.steps, lab)


def plot(folder, model: GeneralizedAction, target: np.ndarray, result: ExecutionResult, simulated: np.ndarray,
         performance: Performance | None, growth: dict[str, Any] | None, start: np.ndarray,
         joints: tuple[int, ...]) -> None:
    units = [f.unit for f in model.features]
    report.features_plot(folder / "features.png", model.feature_names, units, target, simulated,
                         None if performance is None else performance.measured,
                         None if performance is None else performance.camera)
    report.fitness_plot(folder / "fitness.png", result.steps)
    report.time_plot(folder / "time_per_point.png", result.steps, growth)
    report.joints_plot(folder / "joints.png", joints, start, result.joints,
                       None if performance is None else performance.joints[:, list(joints)])

