"""Independent checks of the force model, used by the force tests (no force-solver code reused).

Everything here is derived from a `Cycle` (poses, flapping rate, slides) and the mass
properties, with its own arithmetic: body velocities and accelerations by spectral
differentiation of the sampled poses (the motion is smooth and periodic, so the derivatives
are exact to rounding at a few hundred samples), and the aerodynamic wrench written out from
docs/model.md, "Forces".
"""

from __future__ import annotations

import math

import numpy as np
import trimesh

from app.kinematics import Cycle
from app.kinematics.geometry import reference_geometry

G = 9.81
RHO = 1.225
BODIES = ("crank", "rod", "frame")
#: joint -> (body the wrench acts on with +, body it acts on with -)
ON = {"crank": ("crank", None), "c1": ("rod", "crank"), "c2": ("frame", "rod"),
      "c3": ("frame", None)}


def spectral_rate(values: np.ndarray, period_s: float) -> np.ndarray:
    """d/dt of samples (N, ...) of a smooth function with this period, by FFT."""
    n = values.shape[0]
    k = np.fft.fftfreq(n, d=1.0 / n)
    if n % 2 == 0:
        k[n // 2] = 0.0           # the Nyquist term has no derivative
    spectrum = np.fft.fft(values, axis=0)
    factor = (2j * np.pi / period_s * k).reshape((n,) + (1,) * (values.ndim - 1))
    return np.real(np.fft.ifft(spectrum * factor, axis=0))


def vee(m: np.ndarray) -> np.ndarray:
    return np.stack([m[..., 2, 1], m[..., 0, 2], m[..., 1, 0]], axis=-1)


def body_states(cycle: Cycle, mass) -> dict[str, dict[str, np.ndarray]]:
    """Per body: com (N, 3) m, v and a of the com, omega, angular momentum about the com and
    its rate, all from the poses by spectral differentiation."""
    period = 1.0 / cycle.design.crank_hz
    out = {}
    for b in BODIES:
        T = cycle.poses[b]
        R, t = T[:, :3, :3], T[:, :3, 3] * 1e-3
        com = R @ (mass[b].com_mm * 1e-3) + t
        v = spectral_rate(com, period)
        a = spectral_rate(v, period)
        R_dot = spectral_rate(R, period)
        omega = vee(R_dot @ np.swapaxes(R, -1, -2))
        inertia = R @ mass[b].inertia_kg_m2 @ np.swapaxes(R, -1, -2)
        h = np.einsum("nij,nj->ni", inertia, omega)
        out[b] = {"com": com, "v": v, "a": a, "omega": omega, "h": h,
                  "h_dot": spectral_rate(h, period), "inertia": inertia}
    return out


def kinetic_energy(states, mass) -> np.ndarray:
    return sum(0.5 * mass[b].mass_kg * (s["v"] ** 2).sum(-1)
               + 0.5 * np.einsum("ni,ni->n", s["omega"], s["h"]) for b, s in states.items())


def coefficients(pitch_deg: float) -> tuple[float, float]:
    alpha = 90.0 - pitch_deg
    return (0.225 + 1.58 * math.sin(math.radians(2.13 * alpha - 7.20)),
            1.92 - 1.55 * math.cos(math.radians(2.04 * alpha - 9.82)))


def aero_wrench(cycle: Cycle, root_mm: float):
    """(force (N, 3), moment about the c3 point of the wing root (N, 3), point (N, 3) m,
    lift (N,), power (N,)) of docs/model.md ("Forces"), integrated here by Gauss-Legendre
    quadrature over the blade elements instead of the closed integrals."""
    d = cycle.design
    g = reference_geometry(d)
    R = cycle.poses["frame"][:, :3, :3]
    s = R @ g.lever_dir
    u3 = g.u3
    t = np.cross(u3, s)
    rate = cycle.flap_rate_rad_s
    c_l, c_d = coefficients(d.wing_pitch_deg)
    c = d.wing_chord_mm * 1e-3
    x, w = np.polynomial.legendre.leggauss(12)
    r0, r1 = root_mm * 1e-3, d.wing_span_mm * 1e-3
    r = 0.5 * (r1 - r0) * x + 0.5 * (r1 + r0)
    w = 0.5 * (r1 - r0) * w
    speed2 = (rate[:, None] * r[None]) ** 2                  # (N, Q)
    dl = 0.5 * RHO * c_l * c * speed2 * w                    # lift per element
    dd = 0.5 * RHO * c_d * c * speed2 * w
    sign = np.sign(rate)[:, None, None]
    element_force = dl[..., None] * u3 - sign * dd[..., None] * t[:, None]
    arms = r[None, :, None] * s[:, None, :]
    force = element_force.sum(1)
    moment = np.cross(arms, element_force).sum(1)
    point = (cycle.poses["frame"][:, :3, :3] @ g.p3 + cycle.poses["frame"][:, :3, 3]) * 1e-3
    slide_rate = spectral_rate(cycle.slides_mm[:, 2] * 1e-3, 1.0 / d.crank_hz)
    power = -(moment @ u3 * rate + force @ u3 * slide_rate)
    return force, moment, point, force @ u3, power


def trimesh_bodies(design) -> dict[str, tuple[float, np.ndarray, np.ndarray]]:
    """(mass kg, com mm, inertia about it kg m^2) per moving body, straight from trimesh on
    the part meshes, the wing as a plate span x chord of the areal density."""
    from app.meshes import part_meshes

    g = reference_geometry(design)
    pieces = {b: [] for b in BODIES}
    for name, part in part_meshes(design).items():
        if part.body == "ground":
            continue
        if name == "wing":
            v = part.mesh.vertices
            span, chord = np.ptp(v @ g.lever_dir), np.ptp(v @ g.u3)
            m = design.wing_areal_density_g_m2 * 1e-3 * span * chord * 1e-6
            n = np.cross(g.lever_dir, g.u3)
            inertia = m / 12 * (chord**2 * np.outer(g.lever_dir, g.lever_dir)
                                + span**2 * np.outer(g.u3, g.u3)
                                + (span**2 + chord**2) * np.outer(n, n))
            pieces["frame"].append((m, v.mean(axis=0), inertia))
            continue
        mesh = trimesh.Trimesh(part.vertices, part.faces, process=False)
        mesh.density = design.part_density_g_cm3 * 1e-6
        pieces[part.body].append((mesh.mass, mesh.center_mass, mesh.moment_inertia))
    out = {}
    for b, items in pieces.items():
        m = sum(i[0] for i in items)
        com = sum(i[0] * i[1] for i in items) / m
        inertia = sum(i[2] + i[0] * ((i[1] - com) @ (i[1] - com) * np.eye(3)
                                     - np.outer(i[1] - com, i[1] - com)) for i in items)
        out[b] = (m, com, inertia * 1e-6)
    return out
