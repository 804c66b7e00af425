"""Point-to-point motion with speed and acceleration limits, re-plannable every step.

This is what a drive's profile-position mode does; the emulated iPOS and the `sim` back end's
`pos` mode share it, so both move the same way.
"""
from __future__ import annotations

import numpy as np


def trapezoid_step(position: np.ndarray, velocity: np.ndarray, target: np.ndarray,
                   speed: np.ndarray, acceleration: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Advance (position, velocity) by `dt` toward `target` (element-wise, any consistent units).

    The velocity tracks sign(d)·min(speed, √(a²dt² + 2a|d|) − a·dt), the fastest speed from
    which stepping once and then braking at `acceleration` a still stops at the target,
    changing by at most a·dt per step; within one step of the target it lands there and stops
    (a last velocity step of at most 2·a·dt).
    """
    pos, vel = np.asarray(position, float), np.asarray(velocity, float)
    tgt = np.asarray(target, float)
    vmax, amax = np.abs(np.asarray(speed, float)), np.maximum(np.abs(np.asarray(acceleration, float)), 1e-12)
    dist = tgt - pos
    braking = np.sqrt((amax * dt) ** 2 + 2.0 * amax * np.abs(dist)) - amax * dt
    desired = np.sign(dist) * np.minimum(vmax, braking)
    new_vel = vel + np.clip(desired - vel, -amax * dt, amax * dt)
    new_pos = pos + 0.5 * (vel + new_vel) * dt
    arrived = (np.abs(dist) <= np.abs(new_vel) * dt) | (np.sign(tgt - new_pos) * np.sign(dist) < 0)
    return np.where(arrived, tgt, new_pos), np.where(arrived, 0.0, new_vel)
