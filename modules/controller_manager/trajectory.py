"""A whole timed joint trajectory as the control board runs it: checked once before anything moves,
then sampled every control period.

The path starts where the joints are when the request arrives, taken at rest (velocity 0, unless a
first point at 0 s gives its own velocities), and passes `positions[i]` at `times[i]`. Between points it is linear in joint space, or, when the request gives velocities,
a cubic Hermite segment matching positions and velocities at both ends (C¹, so no velocity jump
at a point). Checks are exact, segment by segment: every point inside the soft limits, and for
Hermite segments the overshoot between points too (the extremes of a cubic); every segment's peak
speed within the joint's max velocity (for a linear segment its constant speed, for a Hermite one
the maximum of a quadratic). A first point at time 0 must be where the joints already are, within
`jump` deg.
"""
from __future__ import annotations

import numpy as np

from shared.contracts.board import JointTrajectory


class Refused(ValueError):
    """A trajectory the board will not start; the message names the point and joint."""


class Plan:
    """Knots (the start, then every point) of one checked trajectory, for joints `joints`."""

    def __init__(self, request: JointTrajectory, joints: list[int], start: np.ndarray, names: list[str],
                 lower: np.ndarray, upper: np.ndarray, max_velocity: np.ndarray, jump: float) -> None:
        """`start`, `lower`, `upper`, `max_velocity`: [J] for `joints`; raises Refused."""
        self.joints, self.names, self.lower, self.upper = joints, names, lower, upper
        self.times = np.asarray(request.times, float)
        positions = np.asarray(request.positions, float).reshape(len(self.times), len(joints))
        velocities = None if request.velocities is None else \
            np.asarray(request.velocities, float).reshape(positions.shape)
        outside = np.argwhere((positions < lower) | (positions > upper))
        if outside.size:
            p, j = outside[0]
            raise Refused(f"point {p}: {self._joint(j)} at {positions[p, j]:g} deg, outside "
                          f"[{lower[j]:g}, {upper[j]:g}]")
        if self.times[0] == 0.0:           # no segment to the first point: it must be here already
            off = np.abs(positions[0] - start)
            if off.max() > jump:
                j = int(np.argmax(off))
                raise Refused(f"point 0 at 0 s: {self._joint(j)} is at {start[j]:g} deg, not "
                              f"{positions[0, j]:g} (a first point at 0 s must be where the joint is)")
            knots, q, v = self.times, positions, velocities
        else:
            knots = np.concatenate([[0.0], self.times])
            q = np.vstack([start, positions])
            v = None if velocities is None else np.vstack([np.zeros(len(joints)), velocities])
        self.knots, self.q, self.v = knots, q, v
        self._check_speed(max_velocity)
        if v is not None:
            self._check_overshoot(lower, upper)

    @property
    def duration(self) -> float:
        return float(self.times[-1])

    @property
    def last(self) -> np.ndarray:
        return self.q[-1]

    def _joint(self, j: int) -> str:
        return f"joint {self.joints[j]} ({self.names[j]})"

    def _point(self, segment: int) -> int:
        """The request's index of the point a segment ends at."""
        return segment + len(self.times) - (len(self.knots) - 1)

    def _coefficients(self) -> tuple[np.ndarray, ...]:
        """Per segment and joint [S, J]: duration T, and the velocity v(s) = a s² + b s + c
        (deg/s, s ∈ [0, 1]) of the Hermite segment."""
        T = np.diff(self.knots)[:, None]
        dq = np.diff(self.q, axis=0)
        m0, m1 = self.v[:-1], self.v[1:]
        return T, -6 * dq / T + 3 * (m0 + m1), 6 * dq / T - 4 * m0 - 2 * m1, m0

    def _check_speed(self, max_velocity: np.ndarray) -> None:
        if len(self.knots) < 2:
            return
        if self.v is None:
            speed = np.abs(np.diff(self.q, axis=0)) / np.diff(self.knots)[:, None]
        else:
            _, a, b, c = self._coefficients()
            with np.errstate(divide="ignore", invalid="ignore"):
                vertex = np.where(a != 0, np.clip(-b / (2 * a), 0.0, 1.0), 0.0)
            speed = np.max([np.abs(c), np.abs(a + b + c), np.abs(a * vertex ** 2 + b * vertex + c)], axis=0)
        fast = np.argwhere(speed > max_velocity * (1 + 1e-9))
        if fast.size:
            s, j = fast[0]
            raise Refused(f"point {self._point(s)}: {self._joint(j)} would need {speed[s, j]:.4g} deg/s from "
                          f"{self.knots[s]:g} s to {self.knots[s + 1]:g} s, beyond its max velocity "
                          f"{max_velocity[j]:g} deg/s")

    def _check_overshoot(self, lower: np.ndarray, upper: np.ndarray) -> None:
        """A Hermite segment may swing past its ends: its extremes (where v(s) = 0) stay inside."""
        _, a, b, c = self._coefficients()
        with np.errstate(divide="ignore", invalid="ignore"):
            root = np.sqrt(np.maximum(b * b - 4 * a * c, 0.0))
            candidates = [np.where(a != 0, (-b + root) / (2 * a), np.where(b != 0, -c / b, 0.0)),
                          np.where(a != 0, (-b - root) / (2 * a), 0.0)]
        for s in candidates:
            s = np.where(np.isfinite(s), np.clip(s, 0.0, 1.0), 0.0)
            q = self._hermite(slice(None), s)
            outside = np.argwhere((q < lower - 1e-9) | (q > upper + 1e-9))
            if outside.size:
                k, j = outside[0]
                raise Refused(f"point {self._point(k)}: {self._joint(j)} would swing to {q[k, j]:g} deg between "
                              f"points, outside [{lower[j]:g}, {upper[j]:g}] (the velocities given overshoot)")

    def _hermite(self, k: slice | int, s: np.ndarray | float) -> np.ndarray:
        """Positions on segment(s) `k` at fraction(s) `s` of their duration."""
        T = np.diff(self.knots)[k]
        if isinstance(k, slice):
            T = T[:, None]
        q0, q1 = self.q[:-1][k], self.q[1:][k]
        m0, m1 = self.v[:-1][k] * T, self.v[1:][k] * T
        s2, s3 = s * s, s * s * s
        return (2 * s3 - 3 * s2 + 1) * q0 + (s3 - 2 * s2 + s) * m0 + (3 * s2 - 2 * s3) * q1 + (s3 - s2) * m1

    def sample(self, t: float) -> tuple[np.ndarray, int]:
        """[J] positions at `t` s after the start, and the last point whose time has passed (-1: none).
        The clip only absorbs rounding: the checks keep the exact path inside the limits."""
        point = int(np.searchsorted(self.times, t, side="right")) - 1
        if t >= self.knots[-1]:
            return self.q[-1].copy(), point
        k = max(int(np.searchsorted(self.knots, t, side="right")) - 1, 0)
        s = (t - self.knots[k]) / (self.knots[k + 1] - self.knots[k])
        q = self.q[k] + s * (self.q[k + 1] - self.q[k]) if self.v is None else self._hermite(k, s)
        return np.clip(q, self.lower, self.upper), point
