"""Quasi-steady aerodynamics of one rigid wing by blade elements (docs/model.md, "Forces").

The wing is the drawn rectangle: leading edge on the lever line (span direction s, normal to
c3) from its root at r0 to its tip at R = `wing_span_mm` from the c3 axis, chord c along -c3.
A blade element at radius r moves at |psi_rate| r along t = c3 x s (the sign of psi_rate);
its angle of attack is alpha = 90 deg - `wing_pitch_deg` all stroke long (an ideal flip at
each reversal). With the Robofly coefficients (Dickinson, Lehmann and Sane 1999) and
K2 = c (R^3 - r0^3) / 3, K3 = c (R^4 - r0^4) / 4:

    lift  L = 1/2 rho C_L psi_rate^2 K2, along +c3;
    drag  D = 1/2 rho C_D psi_rate^2 K2, along -sign(psi_rate) t;
    moment about c3  M3 = -sign(psi_rate) 1/2 rho C_D psi_rate^2 K3;
    power the air takes  P = -(M3 psi_rate + L slide3_rate).

Not modelled (and said so in the validity note): added mass, rotational circulation, wake
capture, wing flexibility. Batched: rates (M, N), vectors (M, N, 3), SI units.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..kinematics.se3 import cross

RHO_AIR = 1.225           # kg/m^3
NU_AIR = 1.5e-5           # m^2/s, kinematic viscosity (for the Reynolds number shown)
VALID_STROKE_CHORDS = (3.0, 5.0)   # where the coefficients were measured
VALID_REYNOLDS = (100.0, 1000.0)


def coefficients(pitch_deg: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
    """(C_L, C_D) at angle of attack alpha = 90 deg - pitch (Dickinson et al. 1999 fits:
    C_L = 0.225 + 1.58 sin(2.13 alpha - 7.20), C_D = 1.92 - 1.55 cos(2.04 alpha - 9.82),
    alpha and the arguments in degrees)."""
    alpha = 90.0 - np.asarray(pitch_deg, dtype=float)
    lift = 0.225 + 1.58 * np.sin(np.radians(2.13 * alpha - 7.20))
    drag = 1.92 - 1.55 * np.cos(np.radians(2.04 * alpha - 9.82))
    return lift, drag


@dataclass(frozen=True)
class WingShape:
    """The blade-element integrals of M wings (SI).

    Attributes:
        root_m, tip_m: (M,) r0 and R from the c3 axis.
        chord_m: (M,).
        k2: (M,) c (R^3 - r0^3) / 3, m^4.
        k3: (M,) c (R^4 - r0^4) / 4, m^5.
        c_lift, c_drag: (M,) the coefficients at the wing's pitch.
    """

    root_m: np.ndarray
    tip_m: np.ndarray
    chord_m: np.ndarray
    k2: np.ndarray
    k3: np.ndarray
    c_lift: np.ndarray
    c_drag: np.ndarray

    @classmethod
    def of(cls, root_mm, tip_mm, chord_mm, pitch_deg) -> WingShape:
        """From (M,) root and tip radii, chord (mm) and pitch (deg)."""
        r0, big_r, c = (np.asarray(v, float) * 1e-3 for v in (root_mm, tip_mm, chord_mm))
        c_lift, c_drag = coefficients(pitch_deg)
        return cls(r0, big_r, c, c * (big_r**3 - r0**3) / 3.0, c * (big_r**4 - r0**4) / 4.0,
                   np.broadcast_to(c_lift, r0.shape), np.broadcast_to(c_drag, r0.shape))

    @property
    def r2_m(self) -> np.ndarray:
        """Second-moment radius sqrt((R^3 - r0^3) / (3 (R - r0))), m."""
        return np.sqrt((self.tip_m**3 - self.root_m**3) / (3.0 * (self.tip_m - self.root_m)))

    @property
    def centre_of_pressure_m(self) -> np.ndarray:
        """K3 / K2: where the lift (and the drag) act along the leading edge, m from c3."""
        return self.k3 / self.k2

    def mean_lift_n(self, psi_rate: np.ndarray) -> np.ndarray:
        """Mean lift (M,) over the sampled cycle, psi_rate (M, N) rad/s."""
        return 0.5 * RHO_AIR * self.c_lift * self.k2 * np.mean(psi_rate**2, axis=-1)


@dataclass(frozen=True)
class AeroLoads:
    """The wrench of the air on one wing at each sample, (M, N) or (M, N, 3), SI.

    Attributes:
        lift_n: along +c3.
        drag_n: magnitude, against the motion.
        force_n: lift plus drag, ground frame.
        moment_n_m: about the c3-axis point of the wing root, ground frame.
        moment_c3_n_m: its component along c3 (M3).
        power_w: the power the air takes from the wing.
    """

    lift_n: np.ndarray
    drag_n: np.ndarray
    force_n: np.ndarray
    moment_n_m: np.ndarray
    moment_c3_n_m: np.ndarray
    power_w: np.ndarray


def aero_power(wing: WingShape, psi_rate: np.ndarray, slide3_rate_m_s: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(lift, drag, M3, power the air takes), each (M, N), of M wings at rates (M, N) rad/s
    and slides along c3 (M, N) m/s: what a force map needs, without the vectors."""
    q = 0.5 * RHO_AIR * psi_rate**2
    lift = q * (wing.c_lift * wing.k2)[:, None]
    drag = q * (wing.c_drag * wing.k2)[:, None]
    m3 = -np.sign(psi_rate) * q * (wing.c_drag * wing.k3)[:, None]
    return lift, drag, m3, -(m3 * psi_rate + lift * slide3_rate_m_s)


def aero_loads(wing: WingShape, psi_rate: np.ndarray, slide3_rate_m_s: np.ndarray,
               u3: np.ndarray, span: np.ndarray) -> AeroLoads:
    """Blade-element loads of M wings over N samples.

    Args:
        psi_rate: (M, N) flapping rate, rad/s.
        slide3_rate_m_s: (M, N) the frame's slide along c3, m/s.
        u3: (M, 3) c3 direction (fixed).
        span: (M, N, 3) span direction s of the wing now (the lever direction, turned).
    """
    lift, drag, m3, power = aero_power(wing, psi_rate, slide3_rate_m_s)
    u3 = np.broadcast_to(u3[:, None, :], span.shape)
    sign = np.sign(psi_rate)[..., None]
    force = lift[..., None] * u3 - sign * drag[..., None] * cross(u3, span)
    # Lift at r s gives r s x u3 (integral K3 where the force has K2); drag -sign D t at r s
    # gives -sign D r u3, since s x t = u3: that is M3.
    lever = (wing.k3 / wing.k2)[:, None, None]
    moment = lever * lift[..., None] * cross(span, u3) + m3[..., None] * u3
    return AeroLoads(lift, drag, force, moment, m3, power)


def stroke_arc_chords(flap_pp_rad: np.ndarray, wing: WingShape) -> np.ndarray:
    """Stroke arc at the second-moment radius, in chords: psi_pp r2 / c."""
    return flap_pp_rad * wing.r2_m / wing.chord_m


def reynolds_number(psi_rate: np.ndarray, wing: WingShape) -> np.ndarray:
    """Mean chord Reynolds number (M,) at r2: mean |psi_rate| r2 c / nu."""
    return np.mean(np.abs(psi_rate), axis=-1) * wing.r2_m * wing.chord_m / NU_AIR

