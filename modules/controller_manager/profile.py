"""Point-to-point motion with speed and acceleration limits, re-plannable every step.

This is what a drive's profile-position mode does; the emulated iPOS and the `sim` back end's
`pos` mode share it, so both move the same way.
"""
from __future__ import annotations

import numpy as np


def trapezoid_step(position: np.ndarray, velocity: np.ndarray, target: np.ndarray,
                   speed: np.ndarray, acceleration: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Advance (position, velocity) by `dt` toward `target` (element-wise, any consistent units).

    Accelerates toward `target` up to `speed`, brakes when the stopping distance reaches the
    remaining distance, and lands exactly on the target once within one step.
    """
    pos, vel = np.asarray(position, float), np.asarray(velocity, float)
    tgt = np.asarray(target, float)
    vmax, amax = np.abs(np.asarray(speed, float)), np.maximum(np.abs(np.asarray(acceleration, float)), 1e-12)
    dist = tgt - pos
    direction = np.sign(dist)
    stopping = vel * vel / (2.0 * amax)
    braking = (np.sign(vel) == direction) & (stopping >= np.abs(dist))
    desired = np.where(braking, 0.0, direction * vmax)
    new_vel = vel + np.clip(desired - vel, -amax * dt, amax * dt)
    new_vel = np.clip(new_vel, -vmax, vmax)
    new_pos = pos + 0.5 * (vel + new_vel) * dt
    overshoot = np.sign(tgt - new_pos) != direction
    arrived = (np.abs(dist) <= np.maximum(np.abs(new_vel), amax * dt) * dt) | (overshoot & (direction != 0))
    return np.where(arrived, tgt, new_pos), np.where(arrived, 0.0, new_vel)
