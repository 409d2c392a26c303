"""Words and plot data of the Forces panel: pure functions of a `ForceCycle` (and of the lift
synthesis), so the tests compare what is shown with `solve_forces` and `synthesize_lift`."""

from __future__ import annotations

import numpy as np

from ..forces import ForceCycle
from ..forces.aero import VALID_REYNOLDS, VALID_STROKE_CHORDS
from ..forces.synthesis import LiftProposal
from ..kinematics import DesignError, parameter_words
from ..kinematics.design import parameter_range
from .plots import BLUE, GREEN, GREY, ORANGE, PURPLE, RED, PlotSpec

JOINT_WORDS = {"crank": "crank bearing", "c1": "c1", "c2": "c2", "c3": "c3 hinge"}
PENDING = "To hover: working out what it would take…"


def _line(label: str, color: str, dash: bool = False) -> dict:
    out = {"label": label, "stroke": color, "width": 2 if not dash else 1.5, "scale": "y"}
    if dash:
        out["dash"] = (6, 4)
    return out


#: The y axis: labels up to "-0.0125" wide, and a tick at least every Y_TICK_SPACE_PX, so a
#: chart of PLOT_HEIGHT shows several ticks whatever the scale (uPlot's default, 30 px,
#: left one "0" on a short chart).
Y_AXIS_PX = 64
Y_TICK_SPACE_PX = 18


def _axes(y_label: str) -> tuple[dict, dict]:
    return ({"label": "crank angle (deg)", "stroke": GREY},
            {"label": y_label, "scale": "y", "side": 3, "stroke": GREY, "size": Y_AXIS_PX,
             "space": Y_TICK_SPACE_PX})


def lift_data(f: ForceCycle) -> tuple[np.ndarray, ...]:
    """(crank deg, lift, drag, mean lift) of one wing, mN, each (N,)."""
    mean = np.full(f.samples, f.summary.wing_mean_lift_mn)
    return f.cycle.crank_deg, 1e3 * f.lift_n, 1e3 * f.drag_n, mean


def torque_data(f: ForceCycle) -> tuple[np.ndarray, ...]:
    """(crank deg, motor torque and its inertia, gravity and air parts), mN m, each (N,)."""
    return (f.cycle.crank_deg, 1e3 * f.motor_torque_n_m, 1e3 * f.torque_inertia_n_m,
            1e3 * f.torque_gravity_n_m, 1e3 * f.torque_aero_n_m)


def power_data(f: ForceCycle) -> tuple[np.ndarray, ...]:
    """(crank deg, motor power, power into the air, mean motor power), mW, each (N,)."""
    mean = np.full(f.samples, f.summary.motor_power_mean_mw)
    return f.cycle.crank_deg, 1e3 * f.motor_power_w, 1e3 * f.aero_power_w, mean


#: The Forces panel's charts; `data` takes a `ForceCycle`.
FORCE_PLOTS: dict[str, PlotSpec] = {
    "lift": PlotSpec(
        "Lift and drag of one wing",
        ({"label": "crank (deg)"}, _line("lift (mN)", BLUE), _line("drag (mN)", ORANGE),
         _line("mean lift", BLUE, dash=True)),
        _axes("force (mN)"), lift_data),
    "torque": PlotSpec(
        "Motor torque and where it goes",
        ({"label": "crank (deg)"}, _line("motor (mN·m)", RED), _line("inertia", PURPLE),
         _line("gravity", GREY), _line("air", GREEN)),
        _axes("torque (mN·m)"), torque_data),
    "power": PlotSpec(
        "Motor power",
        ({"label": "crank (deg)"}, _line("motor (mW)", RED), _line("into the air", GREEN),
         _line("mean motor", RED, dash=True)),
        _axes("power (mW)"), power_data),
}


def headline(f: ForceCycle, hover: tuple | DesignError | None) -> str:
    """What a designer reads first: the lift-to-weight and what it would take to hover.

    Args:
        hover: (by frequency, by amplitude) `LiftProposal`s or a `DesignError` for the
            amplitude, an exception (a `DesignError`, or another a solver raised) if none
            could be made, None while they are computed.
    """
    s, d = f.summary, f.design
    head = (f"**Lift {s.lift_to_weight:.2g} of its {d.vehicle_mass_g:g} g** "
            f"(two wings: {s.mean_lift_mn:.3g} of {s.weight_mn:.3g} mN)")
    if s.lift_to_weight >= 1.0:
        head = (f"**It flies: lift {s.lift_to_weight:.3g} times its {d.vehicle_mass_g:g} g** "
                f"(two wings: {s.mean_lift_mn:.3g} of {s.weight_mn:.3g} mN)")
    if hover is None:
        return f"{head}\n\n{PENDING}"
    if isinstance(hover, Exception):       # a DesignError, or a solver that gave up
        reason = getattr(hover, "reason", "no-solution")
        message = getattr(hover, "message", "the search for a value did not converge.")
        return f"{head}\n\nTo hover: no answer ({reason}): {message}"
    by_hz, by_amplitude = hover
    verb = "would need" if s.lift_to_weight < 1.0 else "hovers at"
    words = f"{verb} about **{by_hz.value:.0f} Hz** at this amplitude"
    if isinstance(by_amplitude, LiftProposal):
        words += (f", or about **{by_amplitude.flap_pp_deg:.0f}°** peak-to-peak at "
                  f"{d.crank_hz:g} Hz")
    lines = [f"{head}: {words}."]
    notes = [_note(by_hz)]
    if isinstance(by_amplitude, LiftProposal):
        notes.append(_note(by_amplitude))
    else:
        notes.append(f"No amplitude reaches it ({by_amplitude.reason}): {by_amplitude.message}")
    lines.append(" ".join(n for n in notes if n))
    return "\n\n".join(line for line in lines if line)


def _note(p: LiftProposal) -> str:
    unit = parameter_range(p.parameter).unit
    what = parameter_words(p.parameter)
    if p.design is not None:
        return f"{what.capitalize()} {p.value:.3g} {unit} does it."
    if not p.in_range:
        rng = parameter_range(p.parameter)
        return (f"{what.capitalize()} {p.value:.3g} {unit} is beyond this lab's "
                f"{rng.min:g}-{rng.max:g} {unit}.")
    why = p.note.split("but then: ")[-1].split(": ")[0].rstrip(".")
    return f"With the {what} at {p.value:.3g} {unit}: {why[:1].lower()}{why[1:]}."


def figures(f: ForceCycle) -> str:
    """Motor torque and power, joint loads, masses and the spring hint, as Markdown."""
    s, d = f.summary, f.design
    loads = " · ".join(f"{JOINT_WORDS[j]} **{1e3 * n:.3g}**" for j, n in
                       s.peak_reaction_n.items())
    return "\n\n".join([
        f"**Motor torque** peak **{s.motor_torque_peak_mn_m:.3g} mN·m** · rms "
        f"{s.motor_torque_rms_mn_m:.3g} ({100 * s.inertial_share:.0f} % of the peak is "
        "inertia)",
        f"**Motor power** mean **{s.motor_power_mean_mw:.3g} mW** · peak "
        f"{s.motor_power_peak_mw:.3g} mW · into the air {s.aero_power_mean_mw:.3g} mW",
        f"**Joint loads** (peak force, mN) {loads}",
        f"**Masses** crank {s.body_mass_mg['crank']:.1f} · rod {s.body_mass_mg['rod']:.1f} · "
        f"frame {s.body_mass_mg['frame']:.1f} mg (wing {s.wing_mass_mg:.1f} mg)",
        f"**Spring hint** {1e3 * s.spring_stiffness_n_m_rad:.3g} mN·m/rad about c3 would "
        f"cancel the frame's inertia at {d.crank_hz:g} Hz",
    ])


def validity(f: ForceCycle) -> str:
    """The quasi-steady model's validity with its numbers, and every force warning."""
    s = f.summary
    lo, hi = VALID_STROKE_CHORDS
    inside = s.stroke_arc_chords >= 1.0
    text = (f"**Validity** ({'inside' if inside else 'outside'} the model's range): the wing "
            f"sweeps **{s.stroke_arc_chords:.2f} chords** at its second-moment radius, Re "
            f"about **{s.reynolds_number:.0f}**; angle of attack {s.angle_of_attack_deg:g}°, "
            f"C_L {s.lift_coefficient:.2f}, C_D {s.drag_coefficient:.2f}. The coefficients "
            f"(Robofly) were measured for strokes of {lo:g}-{hi:g} chords at Re "
            f"{VALID_REYNOLDS[0]:g}-{VALID_REYNOLDS[1]:g}. Not modelled: added mass, "
            "rotational circulation, wake capture, wing flexibility.")
    others = [w for w in f.warnings if w.code != "quasi-steady-validity"]
    return "\n\n".join([text, *(f"**{w.code}**: {w.message}" for w in others)])


def arrow_note(scales: tuple[float, float], length_mm: float) -> str:
    """What an arrow's length means: (joint, lift) scales in mm per N."""
    joints, lift = scales
    return (f"Arrows: joint reactions (what the first body exerts on the second; crank bearing "
            f"black, c1 magenta, c2 teal, c3 brown, as the joint axes) **{length_mm:g} mm = "
            f"{1e3 * length_mm / joints:.3g} mN**; lift on the wing (blue) **{length_mm:g} mm "
            f"= {1e3 * length_mm / lift:.3g} mN**.")
