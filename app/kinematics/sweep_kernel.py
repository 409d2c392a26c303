"""The sweep's compiled loop: the per-cycle figures of many spatial designs, one design at a time.

numba compiles the plain arithmetic of `forms` (the same functions the single-design solver runs
on numpy arrays, in the same order, so a map cell and `solve` agree to the last bit where the
same operations run) into one loop that keeps every intermediate in registers: per design the
form matrices (`forms.coefficients`), the samples (`forms.first_order`), the extreme samples of
the flapping angle, the slides and the tip speeds, and Newton on the flapping extremes
(`forms.flap_newton`). Only what the figures need leaves the loop.

Imported on the first map (numba costs a few tenths of a second to import), compiled on first
use and cached on disk under a name that changes with the source of `forms` and of this module.
"""

from __future__ import annotations

import hashlib
import inspect
import math
import threading
import types

import numba
import numpy as np

from . import forms
from .cycle import Figures, figures_of
from .geometry import ReferenceGeometry
from .summary import settle_extremes

GEOMETRY = ("pin", "u1", "q2", "u2", "p3", "u3")
TRACKED = 8     # slides c1..c3, minus slides c1..c3, lever and wing speed squared

_lock = threading.Lock()
_kernel = None


def figures(geom: ReferenceGeometry, lever_mm: np.ndarray, span_mm: np.ndarray,
            omega: np.ndarray, theta: np.ndarray, rejected: np.ndarray | None = None
            ) -> tuple[Figures, np.ndarray]:
    """Figures of M spatial designs at crank angles theta (N,), as `cycle_figures` gives them
    from `spatial.solve_spatial`, and (M,) True where every slide and rate is finite.

    `rejected` (M,): designs already rejected, which are not solved (their figures are 0 and
    they count as finite)."""
    m = len(omega)
    axes = np.concatenate([getattr(geom, name) for name in GEOMETRY]
                          + [np.asarray(geom.cos_twist_12, dtype=float)[:, None]], axis=1)
    extremes = np.empty((m, 2, 3))
    sampled = np.empty((m, 2, 2))
    triples = np.empty((m, TRACKED, 3))
    finite = np.empty(m, dtype=np.bool_)
    skip = np.zeros(m, dtype=np.bool_) if rejected is None else np.asarray(rejected, np.bool_)
    _compiled()(np.ascontiguousarray(axes), np.ascontiguousarray(skip),
                np.ascontiguousarray(lever_mm, dtype=float),
                np.ascontiguousarray(span_mm, dtype=float), np.ascontiguousarray(omega),
                theta, np.cos(theta), np.sin(theta), extremes, sampled, triples, finite)
    peak = np.arctan2(extremes[..., 2], extremes[..., 1])
    psi_ext = settle_extremes(peak, np.arctan2(sampled[..., 1], sampled[..., 0]))
    return figures_of(np.mod(extremes[..., 0], 2.0 * math.pi), psi_ext, triples), finite


def _compiled():
    global _kernel
    with _lock:
        if _kernel is None:
            _kernel = _build()
        return _kernel


def _build():
    """Compile the forms into one namespace (so they call each other compiled) and the loop."""
    space = dict(vars(forms))
    for name, fn in vars(forms).items():      # compiled lazily: only those the loop calls
        if inspect.isfunction(fn) and fn.__module__ == forms.__name__:
            space[name] = numba.njit(types.FunctionType(fn.__code__, space, name),
                                     error_model="numpy")
    space.update(np=np, math=math, TRACKED=TRACKED)
    digest = hashlib.sha1((inspect.getsource(forms) + inspect.getsource(_loop)).encode())
    name = f"_loop_{digest.hexdigest()[:12]}"   # a new cache entry whenever the math changes
    code = _loop.__code__.replace(co_name=name)
    if hasattr(code, "co_qualname"):
        code = code.replace(co_qualname=name)
    loop = types.FunctionType(code, space, name)
    return numba.njit(loop, cache=True, nogil=True, error_model="numpy")


def _loop(axes, skip, lever, span, omega, theta, cos_t, sin_t, extremes, sampled, triples,
          finite):
    """The compiled loop (names resolve in the namespace `_build` makes).

    axes: (M, 19) pin, u1, q2, u2, p3, u3, cos(twist_12); extremes (M, 2, 3): crank angle,
    cos psi, sin psi at the flapping minimum and maximum; sampled (M, 2, 2): cos psi, sin psi at
    the extreme samples; triples (M, 8, 3): the largest sample of each tracked quantity between
    its neighbours; finite (M,); skip (M,): designs left out (zeros, finite).
    """
    n = cos_t.shape[0]
    buf = np.empty((TRACKED + 4, n))    # tracked quantities, pseudo-angle, cos, sin psi, rate
    for m in range(axes.shape[0]):
        if skip[m]:
            extremes[m] = 0.0
            sampled[m] = 0.0
            triples[m] = 0.0
            finite[m] = True
            continue
        a = axes[m]
        k0, k1, k2 = coefficients((a[0], a[1], a[2]), (a[3], a[4], a[5]),  # noqa: F821
                                  (a[6], a[7], a[8]), (a[9], a[10], a[11]),
                                  (a[12], a[13], a[14]), (a[15], a[16], a[17]), a[18])
        sign = branch_sign(k0, k1)  # noqa: F821
        om, r_lever, r_span = omega[m], lever[m], span[m]
        for j in range(n):
            x, xt = columns(k0, k1, k2, cos_t[j], sin_t[j])  # noqa: F821
            cos_p, sin_p, det, d_psi, s1, s2, s3, d_s3 = first_order(x, xt, sign)  # noqa: F821
            rate, slide = om * d_psi, om * d_s3
            buf[0, j], buf[1, j], buf[2, j] = s1, s2, s3
            buf[3, j], buf[4, j], buf[5, j] = -s1, -s2, -s3
            buf[6, j] = speed_squared(r_lever, rate, slide)  # noqa: F821
            buf[7, j] = speed_squared(r_span, rate, slide)  # noqa: F821
            buf[8, j] = pseudo_angle(cos_p, sin_p)  # noqa: F821
            buf[9, j], buf[10, j], buf[11, j] = cos_p, sin_p, rate
        ok = True
        for j in range(n):
            ok &= (np.isfinite(buf[0, j]) & np.isfinite(buf[1, j]) & np.isfinite(buf[2, j])
                   & np.isfinite(buf[11, j]))
        finite[m] = ok
        for q in range(TRACKED):
            i = np.argmax(buf[q])
            triples[m, q, 0] = buf[q, (i - 1) % n]
            triples[m, q, 1] = buf[q, i]
            triples[m, q, 2] = buf[q, (i + 1) % n]
        for e in range(2):
            i = np.argmin(buf[8]) if e == 0 else np.argmax(buf[8])
            sampled[m, e, 0], sampled[m, e, 1] = buf[9, i], buf[10, i]
            extremes[m, e, 0], extremes[m, e, 1], extremes[m, e, 2] = flap_newton(  # noqa: F821
                k0[:9], k1[:9], k2[:9], sign, theta[i], cos_t[i], sin_t[i])
