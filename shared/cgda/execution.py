"""Execution of a generalized action by evolutionary computation (thesis ch. 6.1, Algorithm 1).

The robot searches, in simulation, the joint trajectory whose effect on the world (the feature
trajectory it produces) matches the generalized feature trajectory. Three strategies:

- `full`: full trajectory evolution, DoF·N genes at once, fitness = distance between the whole
  executed and generalized feature trajectories;
- `individual`: individual evolution, one DoF-gene evolution per point, fitness = distance
  between the feature point reached and the generalized point (spatial features);
- `iet`: incrementally evolved trajectories, point i is evolved while executing points 0..i,
  fitness = distance between the executed and the generalized trajectory up to i (features
  that depend on the past, e.g. % of a wall painted).

The distance for `full` and `iet` is Euclidean (J = ‖X − Y‖, eq. 5.6) or the thesis's DTW
(`shared.cgda.dtw`, as in recognition); for `individual` it is the Euclidean distance between
the two points (DTW of one-point sequences would be half their L1 distance, whose ε is no
radius). A point's evolution stops as soon as its fitness is below ε. Candidates are evaluated in batches by an injected
`evaluate(joint_trajectories[B, P, dof]) -> feature_trajectories[B, P, F]` (the simulator's
rollout service, or any kinematic model), so one optimizer batch is one batch of rollouts.

`Execution.steps()` yields one `Step` per decided point (one for `full`), so a planner can
checkpoint after each and resume with `done=` the steps it has; each point's optimizer is
seeded from (seed, point), so a resumed run equals an uninterrupted one.

Beyond the thesis (`warm_start`, for `individual` and `iet`): each point's search starts at the
point decided before it (the `start` pose for the first), and among the candidates within ε of a
batch the one nearest that point (smallest largest joint move) wins. The next point of a smooth
feature trajectory is usually near the last, so the search is shorter, and the arm's path is too:
its `travel` (the sum of the largest joint move per point, which sets the time at the velocity
limit) is what the planner reports.
"""
from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from shared.cgda.dtw import dtw_independent
from shared.cgda.optimizers import Optimizer, as_bounds, make_optimizer

Evaluator = Callable[[np.ndarray], np.ndarray]
Metric = Callable[[np.ndarray, np.ndarray], np.ndarray]
"""`metric(executed[B, P, F], generalized[P, F]) -> distance[B]`."""

STRATEGIES = ("full", "individual", "iet")


def euclidean(executed: np.ndarray, generalized: np.ndarray) -> np.ndarray:
    """J(X, Y) = ‖X − Y‖ over the whole trajectory (thesis eq. 5.6), for each candidate."""
    return np.linalg.norm((executed - generalized).reshape(executed.shape[0], -1), axis=1)


def dtw(executed: np.ndarray, generalized: np.ndarray) -> np.ndarray:
    """The thesis's DTW, as recognition uses it (eq. 5.5: per-feature normalized cost, summed)."""
    return np.array([dtw_independent(x, generalized) for x in executed])


METRICS: dict[str, Metric] = {"euclidean": euclidean, "dtw": dtw}


@dataclass(frozen=True)
class Progress:
    """Reported after every optimizer batch: point i of N, its generation, totals so far."""
    point: int
    points: int
    generation: int
    evaluations: int
    best_fitness: float


@dataclass(frozen=True)
class Step:
    """The outcome of one evolution: the points [start, start + len(joints)) it decided."""
    start: int
    joints: np.ndarray      # [k, dof] deg, the winner
    features: np.ndarray    # [k, F] features the winner produced at those points
    errors: np.ndarray      # [k] ‖features − generalized‖ per point
    fitness: float          # the winner's fitness (what the optimizer minimised)
    evaluations: int
    generations: int
    seconds: float
    history: np.ndarray     # [batches, 2]: (evaluations, best fitness) after each batch

    @property
    def stop(self) -> int:
        return self.start + len(self.joints)

    def to_dict(self) -> dict[str, Any]:
        """Plain lists and numbers, for a JSON or msgpack checkpoint."""
        return {"start": self.start, "joints": self.joints.tolist(), "features": self.features.tolist(),
                "errors": self.errors.tolist(), "fitness": self.fitness, "evaluations": self.evaluations,
                "generations": self.generations, "seconds": self.seconds, "history": self.history.tolist()}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> Step:
        """Inverse of `to_dict`; a missing or malformed field raises ValueError naming it."""
        def get(name: str, convert: Callable[[Any], Any]) -> Any:
            if name not in d:
                raise ValueError(f"checkpoint step has no field {name!r}")
            try:
                return convert(d[name])
            except (TypeError, ValueError) as e:
                raise ValueError(f"checkpoint step field {name!r} is malformed: {e}") from None

        def array(ndim: int) -> Callable[[Any], np.ndarray]:
            def convert(v: Any) -> np.ndarray:
                a = np.asarray(v, dtype=float)
                if a.ndim != ndim:
                    raise ValueError(f"expected {ndim} dimensions, got shape {a.shape}")
                return a
            return convert

        step = cls(start=get("start", int), joints=get("joints", array(2)), features=get("features", array(2)),
                   errors=get("errors", array(1)), fitness=get("fitness", float),
                   evaluations=get("evaluations", int), generations=get("generations", int),
                   seconds=get("seconds", float), history=get("history", array(2)))
        if not len(step.joints) == len(step.features) == len(step.errors) > 0:
            raise ValueError("checkpoint step: joints, features and errors must have the same number (> 0) of points")
        return step


@dataclass(frozen=True)
class ExecutionResult:
    """A whole execution: the per-step results and their concatenation."""
    strategy: str
    steps: tuple[Step, ...]

    @property
    def joints(self) -> np.ndarray:
        return np.concatenate([s.joints for s in self.steps])

    @property
    def features(self) -> np.ndarray:
        return np.concatenate([s.features for s in self.steps])

    @property
    def errors(self) -> np.ndarray:
        return np.concatenate([s.errors for s in self.steps])

    @property
    def evaluations(self) -> int:
        return sum(s.evaluations for s in self.steps)

    @property
    def seconds(self) -> float:
        return sum(s.seconds for s in self.steps)


@dataclass
class _Run:
    """What the steps of one run share: seed, length, evaluations so far, progress sink."""
    seed: int
    points: int
    evaluations: int
    progress: Callable[[Progress], None] | None


def travel(start: np.ndarray, joints: np.ndarray) -> float:
    """Σ over consecutive points (from `start`) of the largest joint move (deg): the path's time at
    the velocity limit, since every joint of a segment moves in step."""
    path = np.vstack([np.asarray(start, float)[None], np.asarray(joints, float)])
    return float(np.abs(np.diff(path, axis=0)).max(axis=1).sum()) if len(path) > 1 else 0.0


def point_seed(seed: int, point: int) -> int:
    """The optimizer seed of one point: independent of the others, so resuming repeats a run."""
    return int(np.random.SeedSequence([seed, point]).generate_state(1)[0])


@dataclass
class Execution:
    """One strategy over one optimizer, an evaluator and a fitness metric.

    `bounds` is `[dof, 2]` joint limits in degrees; `optimizer` is a name for `make_optimizer`
    with `optimizer_options` (e.g. `{"pop_size": 30}`); `metric` is "euclidean", "dtw" or a
    `Metric`; `epsilon` is the ε stop on a point's fitness (None: run the optimizer's own
    stop rules only). `start` is where the trajectory begins (the evolved joints at the start
    pose; default the middle of the bounds); `warm_start` starts each point's search at the
    previous point and breaks ties within ε by the joint move (see the module docstring).
    """
    evaluate: Evaluator
    bounds: Any
    strategy: str = "iet"
    optimizer: str = "cmaes"
    optimizer_options: Mapping[str, Any] = field(default_factory=dict)
    metric: str | Metric = "euclidean"
    epsilon: float | None = None
    start: Any = None
    warm_start: bool = False

    def __post_init__(self) -> None:
        if self.strategy not in STRATEGIES:
            raise ValueError(f"unknown strategy {self.strategy!r}; choose one of {list(STRATEGIES)}")
        self.bounds = as_bounds(self.bounds)
        if isinstance(self.metric, str):
            if self.metric not in METRICS:
                raise ValueError(f"unknown metric {self.metric!r}; choose one of {sorted(METRICS)}")
            self._metric: Metric = METRICS[self.metric]
        else:
            self._metric = self.metric
        if self.epsilon is not None and not (np.isfinite(self.epsilon) and self.epsilon >= 0):
            raise ValueError(f"epsilon must be a finite number >= 0, got {self.epsilon}")
        self.start = self.bounds.mean(axis=1) if self.start is None else np.asarray(self.start, dtype=float)
        if self.start.shape != (self.dof,) or not np.all((self.start >= self.bounds[:, 0]) &
                                                         (self.start <= self.bounds[:, 1])):      # NaN fails
            raise ValueError(f"start must be {self.dof} joint values within the bounds, got {self.start.tolist()}")
        if self.warm_start and self.strategy == "full":
            raise ValueError("warm_start applies to 'individual' and 'iet', whose points are searched one by one")
        self._optimizer(self.bounds, 0, None)                             # fail early on bad options

    def _optimizer(self, bounds: np.ndarray, seed: int, x0: np.ndarray | None) -> Optimizer:
        """One point's optimizer: ε as its target unless the options say otherwise."""
        warm = {} if x0 is None else {"x0": x0}
        return make_optimizer(self.optimizer, bounds, seed, **{"target": self.epsilon, **warm, **self.optimizer_options})

    @property
    def dof(self) -> int:
        return self.bounds.shape[0]

    def run(self, generalized: Any, seed: int, *, done: Iterable[Step] = (),
            progress: Callable[[Progress], None] | None = None) -> ExecutionResult:
        """Runs (or finishes, given the `done` steps of an earlier run) the whole execution."""
        done = tuple(done)
        return ExecutionResult(self.strategy, done + tuple(self.steps(generalized, seed, done=done, progress=progress)))

    def steps(self, generalized: Any, seed: int, *, done: Iterable[Step] = (),
              progress: Callable[[Progress], None] | None = None) -> Iterator[Step]:
        """Yields the remaining steps one by one; raise from `progress` to cancel mid-point."""
        target = self._checked_target(generalized)
        done = self._checked_done(tuple(done), target)
        n = len(target)
        run = _Run(seed, n, sum(s.evaluations for s in done), progress)
        if self.strategy == "full":
            if not done:
                yield self._evolve(run, target, 0, np.tile(self.bounds, (n, 1)),
                                   lambda X: X.reshape(len(X), n, self.dof), self._metric)
            return
        decided = [s.joints for s in done]
        for i in range(sum(len(j) for j in decided), n):
            previous = decided[-1][-1] if decided else self.start
            near = previous if self.warm_start else None
            if self.strategy == "individual":
                step = self._evolve(run, target[i:i + 1], i, self.bounds, lambda X: X[:, None, :], euclidean, near)
            else:
                prefix = np.concatenate(decided) if decided else np.empty((0, self.dof))
                step = self._evolve(run, target[:i + 1], i, self.bounds,
                                    lambda X: np.concatenate([np.broadcast_to(prefix, (len(X), *prefix.shape)),
                                                              X[:, None, :]], axis=1), self._metric, near)
            decided.append(step.joints)
            yield step

    def _evolve(self, run: _Run, generalized: np.ndarray, start: int, bounds: np.ndarray,
                trajectories: Callable[[np.ndarray], np.ndarray], metric: Metric,
                near: np.ndarray | None = None) -> Step:
        """Evolves the genes of points [start, start + k) (k = genes / dof): each candidate stands
        for the joint trajectory `trajectories(X)`, whose last k points are the ones evolved and
        whose features are compared by `metric` with `generalized` (the target over the same points).
        With `near` (one point, k = 1) the search starts there, and a batch's candidates within ε
        are ranked by their largest joint move from it instead of by fitness."""
        t0 = time.perf_counter()
        opt = self._optimizer(bounds, point_seed(run.seed, start), near)
        best: tuple[tuple[int, float], float, np.ndarray, np.ndarray] | None = None   # (rank, f, x, features)
        while not opt.stop():
            X = opt.ask()
            Q = trajectories(X)
            F = self._rollout(Q, generalized.shape[1])
            f = metric(F, generalized)
            opt.tell(X, f)
            f = np.where(np.isfinite(f), f, np.inf)
            inside = (f < self.epsilon) if near is not None and self.epsilon is not None else np.zeros(len(f), bool)
            key = np.where(inside, np.abs(X - near).max(axis=1) if near is not None else f, f)
            i = int(np.lexsort((key, ~inside))[0])             # within ε first, then by move; else by fitness
            rank = (0 if inside[i] else 1, float(key[i]))
            if np.isfinite(f[i]) and (best is None or rank < best[0]):
                best = (rank, float(f[i]), X[i].copy(), F[i])
            if run.progress is not None:
                run.progress(Progress(start, run.points, opt.generations, run.evaluations + opt.evaluations, opt.best.f))
        if best is None:
            raise RuntimeError(f"every rollout for point {start} gave non-finite features or fitness")
        run.evaluations += opt.evaluations
        k = len(bounds) // self.dof
        _, fitness, x, best_features = best
        features = best_features[-k:]
        return Step(start=start, joints=x.reshape(k, self.dof), features=features,
                    errors=np.linalg.norm(features - generalized[-k:], axis=1), fitness=fitness,
                    evaluations=opt.evaluations, generations=opt.generations,
                    seconds=time.perf_counter() - t0, history=np.array(opt.history, dtype=float))

    def _rollout(self, Q: np.ndarray, features: int) -> np.ndarray:
        F = np.asarray(self.evaluate(Q), dtype=float)
        if F.ndim != 3 or F.shape[:2] != Q.shape[:2] or F.shape[2] != features:
            raise ValueError(f"evaluate() returned features of shape {F.shape} for joint trajectories of shape "
                             f"{Q.shape}; expected {(*Q.shape[:2], features)}")
        return F

    def _checked_target(self, generalized: Any) -> np.ndarray:
        target = np.asarray(generalized, dtype=float)
        if target.ndim != 2 or target.shape[0] == 0 or target.shape[1] == 0:
            raise ValueError(f"generalized feature trajectory must have shape [points, features], got {target.shape}")
        bad = np.argwhere(~np.isfinite(target))
        if bad.size:
            raise ValueError(f"generalized feature trajectory has a non-finite value at point {bad[0][0]}, "
                             f"feature {bad[0][1]}")
        return target

    def _checked_done(self, done: tuple[Step, ...], target: np.ndarray) -> tuple[Step, ...]:
        points, n_features = target.shape
        start = 0
        for k, s in enumerate(done):
            if s.start != start:
                raise ValueError(f"done step {k} starts at point {s.start}, expected {start}")
            if s.joints.shape[1:] != (self.dof,) or s.features.shape[1:] != (n_features,):
                raise ValueError(f"done step {k} has joints {s.joints.shape} and features {s.features.shape}; "
                                 f"expected {self.dof} joints and {n_features} features per point")
            out = np.argwhere((s.joints < self.bounds[:, 0]) | (s.joints > self.bounds[:, 1]) | ~np.isfinite(s.joints))
            if out.size:
                p, j = out[0]
                raise ValueError(f"done step {k}: joint {j} at point {s.start + p} is {s.joints[p, j]} deg, "
                                 f"outside [{self.bounds[j, 0]}, {self.bounds[j, 1]}]")
            start = s.stop
        if start > points or (self.strategy == "full" and start not in (0, points)):
            raise ValueError(f"done steps cover {start} points, which does not fit a {self.strategy!r} "
                             f"execution of {points} points")
        return done
