"""Optimizers for CGDA execution (thesis ch. 6.1 / 7.3) behind one ask/tell interface.

`ask()` hands out a batch of candidates that can be evaluated in parallel (one batch of
simulator rollouts), `tell(X, f)` returns their fitness (minimised). Both optimizers share the
stop rules of the thesis: `patience` generations without improvement of the best fitness, plus
an evaluation budget and a target fitness (the ε stop of the execution strategies).

- `SteadyStateGA`: the thesis's steady-state GA (ECF `SteadyStateTournament`, floating-point
  genotype): tournaments of 3, the worst of each is replaced by the offspring of the other two,
  the child is mutated with probability `mutation_prob`.
- `CMAES`: pycma's `CMAEvolutionStrategy` on the bounds rescaled to the unit cube, so `sigma0`
  is a fraction of every gene's range.

`make_optimizer(name, bounds, seed, **options)` builds one of the registered presets (`PRESETS`);
`options` override any of the preset's settings:

- `ga` (the `thesis` preset, thesis 7.3): population 30, tournament of 3, mutation 0.7, stop
  after 10 generations (10 × 30 evaluations, ECF's generation) without improvement, one
  tournament per `ask()` (`batch=1`, ECF's sequential loop: each child joins the population
  before the next tournament is drawn). A planner evaluates each ask() as one batch of
  rollouts, so this preset sends batches of one candidate: correct but slow over a rollout pool.
- `ga-lab` (the lab's ECF files for IET, xgnitive evMono5): population 50, mutation 0.6, genes in
  [−15, 90]° intersected with the given bounds, no patience: it stops at the target the caller
  gives (the ε of the execution) or at `max_evaluations`, and needs one of them. Sequential.
  The lab's range fits its right arm; TEO's left arm needs negative angles for CLEAN, so pass
  `gene_bounds=None` to search the joint limits.
- `ga-batched`: the thesis GA drawing pop/3 *disjoint* tournaments per `ask()` (the setting
  shipped before these presets), so a batch of 10 children can be rolled out in parallel.
- `cmaes`: `CMAES` with its defaults.

What the stop rule does (`benchmarks/ga_ablation.py`, CLEAN by individual evolution, kinematic
TEO left arm, 10 seeds): the thesis GA misses by a few mm (`ga` 2/10 runs with every point
within 20 mm, `ga-batched` 3/10) because 10 generations without improvement end an evolution
that reset mutation and crossover refine slowly; whatever lets it go on (target-fitness stop
8/10, population 50 hence 500-evaluation patience 9/10, `ga-lab` on the joint limits 10/10) or
refine locally (Gaussian mutation 8/10) succeeds. The batched and sequential loops do alike.
"""
from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, Literal

import cma
import numpy as np


@dataclass(frozen=True)
class Best:
    """Best candidate seen so far."""
    x: np.ndarray
    f: float


def as_bounds(bounds: Any) -> np.ndarray:
    """Validates `bounds` as a `[dim, 2]` array of finite (lower, upper) pairs with lower < upper."""
    b = np.asarray(bounds, dtype=float)
    if b.ndim != 2 or b.shape[1] != 2 or b.shape[0] == 0:
        raise ValueError(f"bounds must have shape [dim, 2] (lower, upper per gene), got {b.shape}")
    bad = np.flatnonzero(~np.isfinite(b).all(axis=1) | (b[:, 0] >= b[:, 1]))
    if bad.size:
        i = int(bad[0])
        raise ValueError(f"bounds of gene {i} must be finite with lower < upper, got {b[i].tolist()}")
    return b


def checked_x0(x0: Any, bounds: np.ndarray) -> np.ndarray:
    """`x0` as a vector of one value per gene within `bounds` (a warm start)."""
    x = np.asarray(x0, dtype=float)
    if x.shape != (bounds.shape[0],) or not np.all((bounds[:, 0] <= x) & (x <= bounds[:, 1])):
        raise ValueError(f"x0 must be a vector of {bounds.shape[0]} values within the bounds, got {x0!r}")
    return x


def within(bounds: np.ndarray, gene_bounds: Any) -> np.ndarray:
    """`bounds` narrowed to the (lower, upper) `gene_bounds` shared by every gene."""
    g = np.asarray(gene_bounds, dtype=float)
    if g.shape != (2,) or not np.all(np.isfinite(g)) or g[0] >= g[1]:
        raise ValueError(f"gene_bounds must be finite (lower, upper) with lower < upper, got {gene_bounds!r}")
    narrowed = np.column_stack([np.maximum(bounds[:, 0], g[0]), np.minimum(bounds[:, 1], g[1])])
    empty = np.flatnonzero(narrowed[:, 0] >= narrowed[:, 1])
    if empty.size:
        i = int(empty[0])
        raise ValueError(f"gene {i}: bounds {bounds[i].tolist()} do not overlap gene_bounds {g.tolist()}")
    return narrowed


class Optimizer(ABC):
    """Ask/tell minimiser within box bounds, with the shared stop rules.

    A *generation* is `generation_size` evaluations (the population size for the GA, λ for
    CMA-ES); `stop()` is true after `patience` whole generations in which the best fitness did
    not decrease (`None`: no such rule), after `max_evaluations`, or once the best fitness is
    below `target`.
    """

    def __init__(self, bounds: Any, *, generation_size: int, patience: int | None = 10,
                 max_evaluations: int | None = None, target: float | None = None) -> None:
        self.bounds = as_bounds(bounds)
        if generation_size < 1:
            raise ValueError(f"generation_size must be >= 1, got {generation_size}")
        if patience is not None and patience < 1:
            raise ValueError(f"patience must be >= 1, got {patience}")
        if max_evaluations is not None and max_evaluations < 1:
            raise ValueError(f"max_evaluations must be >= 1, got {max_evaluations}")
        self.generation_size = generation_size
        self.patience = patience
        self.max_evaluations = max_evaluations
        self.target = target
        self.evaluations = 0
        self.generations = 0
        self.stalled = 0                        # whole generations without improvement
        self._in_generation = 0                 # evaluations into the current generation
        self.history: list[tuple[int, float]] = []   # (evaluations, best f) after each tell
        self._best: Best | None = None
        self._best_at_generation = np.inf
        self._pending: np.ndarray | None = None

    @property
    def dim(self) -> int:
        return self.bounds.shape[0]

    @property
    def best(self) -> Best:
        if self._best is None:
            raise RuntimeError("no candidate has been evaluated yet: call ask() and tell() first")
        return self._best

    def ask(self) -> np.ndarray:
        """Next batch of candidates `[batch, dim]`, always within the bounds."""
        if self._pending is not None:
            raise RuntimeError("ask() called twice: tell() the fitness of the previous batch first")
        X = np.clip(self._ask(), self.bounds[:, 0], self.bounds[:, 1])
        self._pending = X
        return X.copy()

    def tell(self, X: np.ndarray, f: Any) -> None:
        """Fitness `f[batch]` of the batch `X` from the last `ask()`; NaN and ±inf count as the worst."""
        if self._pending is None:
            raise RuntimeError("tell() without a pending ask()")
        X = np.asarray(X, dtype=float)
        if X.shape != self._pending.shape or not np.array_equal(X, self._pending):
            raise ValueError(f"tell() needs the {self._pending.shape} candidates returned by the last ask()")
        f = np.asarray(f, dtype=float)
        if f.shape != (X.shape[0],):
            raise ValueError(f"fitness must have shape ({X.shape[0]},), one value per candidate, got {f.shape}")
        f = np.where(np.isfinite(f), f, np.inf)
        self._tell(f)
        self._pending = None
        i = int(np.argmin(f))
        if self._best is None or f[i] < self._best.f:
            self._best = Best(X[i].copy(), float(f[i]))
        self.evaluations += X.shape[0]
        self._in_generation += X.shape[0]
        while self._in_generation >= self.generation_size:
            self._in_generation -= self.generation_size
            self.generations += 1
            self.stalled = 0 if self._best.f < self._best_at_generation else self.stalled + 1
            self._best_at_generation = self._best.f
        self.history.append((self.evaluations, self._best.f))

    def stop(self) -> bool:
        """True once any stop rule holds (see the class docstring) or the method has converged."""
        if self._best is not None and self.target is not None and self._best.f < self.target:
            return True
        if self.max_evaluations is not None and self.evaluations >= self.max_evaluations:
            return True
        return (self.patience is not None and self.stalled >= self.patience) or self._converged()

    @abstractmethod
    def _ask(self) -> np.ndarray: ...

    @abstractmethod
    def _tell(self, f: np.ndarray) -> None:
        """Receives the fitness of `self._pending` (non-finite values already mapped to +inf)."""

    def _converged(self) -> bool:
        return False


Crossover = Literal["arithmetic", "blx", "mixed"]
Mutation = Literal["reset", "gaussian"]


class SteadyStateGA(Optimizer):
    """The thesis's steady-state tournament GA (ECF `SteadyStateTournament` on `FloatingPoint`).

    The first `ask()` returns the random initial population. Each later `ask()` draws `batch`
    tournaments of 3 *disjoint* individuals; for each, the two best are crossed and the child,
    mutated with probability `mutation_prob`, replaces the worst (unconditionally, as in ECF).
    `batch=1` (the default) is exactly ECF's sequential loop; `batch=None` draws pop/3 disjoint
    tournaments, independent so they can be evaluated in parallel. A generation is `pop_size`
    evaluations. `gene_bounds` (lower, upper), when given, narrows every gene's bounds to it
    (the lab's genes in [−15, 90]°). `x0`, when given, is one individual of the initial
    population (a warm start; the others stay uniform, so the search is not narrowed).

    Crossover (ECF picks one of the enabled operators at random per mating): `arithmetic`
    (child = a·p1 + (1−a)·p2, a ~ U(0, 1)), `blx` (BLX-α, α = `blx_alpha`) or `mixed` (either).
    Mutation: `reset` one random gene uniformly within its bounds (ECF `FloatingPointMutSimple`)
    or `gaussian` noise of `gaussian_sigma`·range on every gene.
    """

    def __init__(self, bounds: Any, seed: int | None = None, *, pop_size: int = 30,
                 batch: int | None = 1, mutation_prob: float = 0.7, crossover: Crossover = "mixed",
                 mutation: Mutation = "reset", blx_alpha: float = 0.5, gaussian_sigma: float = 0.05,
                 gene_bounds: tuple[float, float] | None = None, x0: Any = None, patience: int | None = 10,
                 max_evaluations: int | None = None, target: float | None = None) -> None:
        bounds = as_bounds(bounds) if gene_bounds is None else within(as_bounds(bounds), gene_bounds)
        self.x0 = None if x0 is None else checked_x0(x0, bounds)
        if patience is None and max_evaluations is None and target is None:
            raise ValueError("the GA needs a stop rule: patience, max_evaluations or target")
        if pop_size < 3:
            raise ValueError(f"pop_size must be >= 3 for tournaments of 3, got {pop_size}")
        batch = pop_size // 3 if batch is None else batch
        if not 1 <= batch <= pop_size // 3:
            raise ValueError(f"batch must be in [1, pop_size // 3 = {pop_size // 3}] (disjoint tournaments), got {batch}")
        if not 0.0 <= mutation_prob <= 1.0:
            raise ValueError(f"mutation_prob must be in [0, 1], got {mutation_prob}")
        if crossover not in ("arithmetic", "blx", "mixed"):
            raise ValueError(f"crossover must be 'arithmetic', 'blx' or 'mixed', got {crossover!r}")
        if mutation not in ("reset", "gaussian"):
            raise ValueError(f"mutation must be 'reset' or 'gaussian', got {mutation!r}")
        super().__init__(bounds, generation_size=pop_size, patience=patience,
                         max_evaluations=max_evaluations, target=target)
        self.pop_size, self.batch, self.mutation_prob = pop_size, batch, mutation_prob
        self.crossover, self.mutation = crossover, mutation
        self.blx_alpha, self.gaussian_sigma = blx_alpha, gaussian_sigma
        self.rng = np.random.default_rng(seed)
        self.population: np.ndarray | None = None
        self.fitness: np.ndarray | None = None
        self._worst: np.ndarray | None = None     # slots the pending children replace

    def _ask(self) -> np.ndarray:
        lo, hi = self.bounds[:, 0], self.bounds[:, 1]
        if self.population is None:
            first = self.rng.uniform(lo, hi, size=(self.pop_size, self.dim))
            if self.x0 is not None:
                first[0] = self.x0
            return first
        tournaments = self.rng.permutation(self.pop_size)[: 3 * self.batch].reshape(self.batch, 3)
        ranked = np.take_along_axis(tournaments, np.argsort(self.fitness[tournaments], axis=1), axis=1)
        self._worst = ranked[:, 2]
        return np.array([self._mutate(self._cross(self.population[a], self.population[b]))
                         for a, b in ranked[:, :2]])

    def _tell(self, f: np.ndarray) -> None:
        if self.population is None:
            self.population, self.fitness = self._pending.copy(), f.copy()
        else:
            self.population[self._worst], self.fitness[self._worst] = self._pending, f

    def _cross(self, p1: np.ndarray, p2: np.ndarray) -> np.ndarray:
        kind = self.crossover if self.crossover != "mixed" else ("arithmetic", "blx")[self.rng.integers(2)]
        if kind == "arithmetic":
            a = self.rng.uniform()
            return a * p1 + (1.0 - a) * p2
        low, high = np.minimum(p1, p2), np.maximum(p1, p2)
        spread = self.blx_alpha * (high - low)
        return self.rng.uniform(low - spread, high + spread)

    def _mutate(self, x: np.ndarray) -> np.ndarray:
        lo, hi = self.bounds[:, 0], self.bounds[:, 1]
        if self.rng.uniform() >= self.mutation_prob:
            return x
        x = x.copy()
        if self.mutation == "reset":
            j = self.rng.integers(self.dim)
            x[j] = self.rng.uniform(lo[j], hi[j])
        else:
            x += self.rng.normal(0.0, self.gaussian_sigma * (hi - lo))
        return x


class CMAES(Optimizer):
    """pycma's CMA-ES on the bounds mapped to [0, 1]^dim (`sigma0` is a fraction of each range).

    The sampler draws from its own seeded generator (pycma's `randn` option) instead of the global
    numpy state, so interleaved runs stay repeatable. When pycma's own stop tests fire (tolx,
    tolstagnation, flat fitness, …) before the target, it restarts from a new random point with
    twice the population, up to `restarts` times (IPOP, as `cma.fmin(restarts=, incpopsize=2)`).
    `patience` defaults to off because λ is small (7 at 3-D): "10 generations" would be only 70
    evaluations. Discrete features (e.g. % painted) give flat populations until the first hit,
    which pycma's tolfun/tolfunhist would take for convergence; they are off, and flat fitness
    is allowed for `FLAT_ITERATIONS` iterations. Convergence is declared at steps below `TOLX`
    of each range (0.02° for a 200° joint, below encoder resolution) rather than pycma's 1e-11,
    so a run stuck in a local minimum (e.g. against a joint limit) restarts early.
    """

    FLAT_ITERATIONS = 10
    TOLX = 1e-4

    def __init__(self, bounds: Any, seed: int | None = None, *, sigma0: float = 0.3,
                 popsize: int | None = None, x0: Any = None, restarts: int = 3, patience: int | None = None,
                 max_evaluations: int | None = None, target: float | None = None) -> None:
        b = as_bounds(bounds)
        if not 0.0 < sigma0 <= 1.0:
            raise ValueError(f"sigma0 is a fraction of the range and must be in (0, 1], got {sigma0}")
        if restarts < 0:
            raise ValueError(f"restarts must be >= 0, got {restarts}")
        self.rng = np.random.default_rng(seed)
        self.sigma0, self.restarts_left = sigma0, restarts
        self._u0 = None if x0 is None else (checked_x0(x0, b) - b[:, 0]) / (b[:, 1] - b[:, 0])
        self.es = self._strategy(b.shape[0], self._u0, popsize)
        super().__init__(b, generation_size=self.es.popsize, patience=patience,
                         max_evaluations=max_evaluations, target=target)
        self._u: list[np.ndarray] | None = None

    def _strategy(self, dim: int, u0: np.ndarray | None, popsize: int | None) -> cma.CMAEvolutionStrategy:
        options: dict[str, Any] = {
            "bounds": [0.0, 1.0], "seed": np.nan, "verbose": -9, "verb_log": 0, "verb_disp": 0,
            "randn": lambda lam, n: self.rng.standard_normal((lam, n)),
            "tolflatfitness": self.FLAT_ITERATIONS, "tolfun": 0.0, "tolfunhist": 0.0, "tolx": self.TOLX,
        }
        if popsize is not None:
            options["popsize"] = popsize
        return cma.CMAEvolutionStrategy(self.rng.uniform(size=dim) if u0 is None else u0, self.sigma0, options)

    def _ask(self) -> np.ndarray:
        self._u = self.es.ask()
        lo, hi = self.bounds[:, 0], self.bounds[:, 1]
        return lo + np.clip(np.array(self._u), 0.0, 1.0) * (hi - lo)

    def _tell(self, f: np.ndarray) -> None:
        # pycma ranks the values; a value beyond every finite one stands in for a failed rollout.
        finite = f[np.isfinite(f)]
        worst = (np.max(np.abs(finite)) * 10.0 + 1.0) if finite.size else 1.0
        self.es.tell(self._u, np.where(np.isfinite(f), f, worst).tolist())

    def _converged(self) -> bool:
        if not self.es.stop():
            return False
        if self.restarts_left == 0:
            return True
        self.restarts_left -= 1
        self.es = self._strategy(self.dim, self._u0, 2 * self.es.popsize)
        self.generation_size = self.es.popsize
        return False


@dataclass(frozen=True)
class Preset:
    """A named optimizer setting: the class and the options it is built with."""
    cls: type[Optimizer]
    options: dict[str, Any]


PRESETS: dict[str, Preset] = {
    "ga": Preset(SteadyStateGA, {"pop_size": 30, "batch": 1, "mutation_prob": 0.7, "patience": 10}),
    "ga-lab": Preset(SteadyStateGA, {"pop_size": 50, "batch": 1, "mutation_prob": 0.6,
                                     "gene_bounds": (-15.0, 90.0), "patience": None}),
    "ga-batched": Preset(SteadyStateGA, {"pop_size": 30, "batch": None, "mutation_prob": 0.7, "patience": 10}),
    "cmaes": Preset(CMAES, {}),
}


def make_optimizer(name: str, bounds: Any, seed: int | None = None, **options: Any) -> Optimizer:
    """Builds the preset registered as `name` (see the module docstring); `options` override its settings."""
    try:
        preset = PRESETS[name]
    except KeyError:
        raise ValueError(f"unknown optimizer {name!r}; choose one of {sorted(PRESETS)}") from None
    try:
        return preset.cls(bounds, seed, **{**preset.options, **options})
    except TypeError as e:
        raise ValueError(f"bad options for optimizer {name!r}: {e}") from None
