"""Shared by the kinematics benchmarks: the bare-law baseline and the timing helpers.

The bare law is what a hand-written numpy script would do for the perpendicular-hinge designs:
tan(psi) = tan(delta) sin(theta), its rate and acceleration, and one tip on its circle about c3
(position, velocity, acceleration), on the same samples. Its cost is the floor a closed-loop
solve is measured against (the ratio carries across machines, the absolute time does not).
"""

from __future__ import annotations

import statistics
import time

import numpy as np


def bare_law(tan_delta: np.ndarray, omega: np.ndarray, radius: np.ndarray,
             theta: np.ndarray) -> tuple[np.ndarray, ...]:
    """psi (M, N), its rate (rad/s) and acceleration (rad/s^2), and one tip's position,
    velocity and acceleration (M, N, 2) in the plane normal to c3, for M designs (tan delta,
    crank speed rad/s, tip radius mm, each (M,))."""
    t, om, r = tan_delta[:, None], omega[:, None], radius[:, None]
    sin_t, cos_t = np.sin(theta), np.cos(theta)
    s = t * sin_t
    q = 1.0 + s * s
    psi = np.arctan(s)
    rate = om * t * cos_t / q
    accel = -om * om * s * (q + 2.0 * (t * cos_t) ** 2) / (q * q)
    c, n = np.cos(psi), np.sin(psi)
    tip = np.stack([r * c, r * n], axis=-1)
    velocity = np.stack([-r * n * rate, r * c * rate], axis=-1)
    along, normal = -r * rate * rate, r * accel     # centripetal and tangential parts
    acceleration = np.stack([along * c - normal * n, along * n + normal * c], axis=-1)
    return psi, rate, accel, tip, velocity, acceleration


def median_time(fn, repeats: int, warmup: int = 1) -> float:
    """Median wall time (s) of fn() over `repeats` runs after `warmup` runs."""
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)
