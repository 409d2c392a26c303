"""The planar mechanisms: closed forms against an independent numeric loop closure (scipy root
on the loop equations, continued sample to sample), the laws they must obey, and a named
reason for every design that cannot move."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from scipy.optimize import minimize_scalar

from app.kinematics import MECHANISMS, PRESETS, DesignError, solve
from app.kinematics.mechanisms import FourBar, ScotchYoke, SliderCrank, SlottedLever
from app.kinematics.mechanisms.common import field_range

TOL = 1e-9
SAMPLES = 72
FAST = settings(max_examples=20, deadline=None,
                suppress_health_check=[HealthCheck.filter_too_much, HealthCheck.too_slow])


def _newton(equations, guess, theta):
    """Solve the loop equations at every crank angle by Newton's method (Jacobian by central
    differences), each sample from the last solution."""
    out, x = [], np.asarray(guess, float)
    for t in theta:
        for _ in range(60):
            f = np.asarray(equations(x, t), float)
            if np.max(np.abs(f)) < 1e-13:
                break
            jac = np.empty((len(f), len(x)))
            for j in range(len(x)):
                h = np.zeros(len(x))
                h[j] = 1e-6
                jac[:, j] = (np.subtract(equations(x + h, t), equations(x - h, t))) / 2e-6
            x = x - np.linalg.solve(jac, f)
        assert np.max(np.abs(equations(x, t))) < 1e-12      # the loop is closed
        out.append(x.copy())
    return np.array(out)


# ---- each mechanism's loop equations, written from its drawing, not from its module


def four_bar_loop(d: FourBar):
    a, b, c, g = d.crank_mm, d.coupler_mm, d.rocker_mm, d.ground_mm

    def eq(q, t):       # B + b e(phi3) - D - c e(phi4) = 0
        p3, p4 = q
        return [a * math.cos(t) + b * math.cos(p3) - g - c * math.cos(p4),
                a * math.sin(t) + b * math.sin(p3) - c * math.sin(p4)]
    # start: the assembly at crank angle 0, C where the circles about B and D cross, on the
    # left of B -> D for branch +1
    f = g - a
    along = (f * f + c * c - b * b) / (2 * f)       # from D towards B
    up = math.sqrt(c * c - along * along)
    cx, cy = g - along, up * d.branch
    return eq, [math.atan2(cy, cx - a), math.atan2(cy, cx - g)], lambda q: q[:, 1]


def yoke_loop(d: ScotchYoke):
    r, arm = d.crank_radius_mm, d.lever_arm_mm

    def eq(q, t):       # the yoke holds the pin; the lever's slot passes through the yoke pin
        y, psi = q
        return [y - r * math.sin(t), arm * math.sin(psi) - y * math.cos(psi)]
    return eq, [0.0, 0.0], lambda q: q[:, 1]


def slider_loop(d: SliderCrank, mid: float):
    a, l, e, arm = d.crank_radius_mm, d.rod_length_mm, d.offset_mm, d.lever_arm_mm

    def eq(q, t):       # |S - B| = l; the lever from (mid, e + L) passes through (s, e)
        s, psi = q
        return [(s - a * math.cos(t)) ** 2 + (e - a * math.sin(t)) ** 2 - l * l,
                (s - mid) * math.cos(psi) - arm * math.sin(psi)]
    return eq, [a + l, 0.0], lambda q: q[:, 1] - math.pi / 2


def slotted_loop(d: SlottedLever):
    a, dist, e = d.crank_radius_mm, d.pivot_distance_mm, d.slot_offset_mm

    def eq(q, t):       # the pin on the slot line: n(phi) . (B - P) = e
        (phi,) = q
        bx, by = a * math.cos(t) - dist, a * math.sin(t)
        return [-math.sin(phi) * bx + math.cos(phi) * by - e]
    return eq, [math.pi], lambda q: q[:, 0]


def slider_mid(d: SliderCrank) -> float:
    """Middle of the slider's travel, found numerically on the rod's loop."""
    a, l, e = d.crank_radius_mm, d.rod_length_mm, d.offset_mm

    def s(t):
        return a * math.cos(t) + math.sqrt(l * l - (e - a * math.sin(t)) ** 2)
    hi = -minimize_scalar(lambda t: -s(t), bounds=(-1.5, 1.5), method="bounded",
                          options={"xatol": 1e-12}).fun
    lo = minimize_scalar(s, bounds=(1.6, 4.7), method="bounded", options={"xatol": 1e-12}).fun
    return 0.5 * (hi + lo)


def loop_of(design):
    """(loop equations, first guess, output angle of the solutions) of a design."""
    if isinstance(design, SliderCrank):
        return slider_loop(design, slider_mid(design))
    return {FourBar: four_bar_loop, ScotchYoke: yoke_loop,
            SlottedLever: slotted_loop}[type(design)](design)


def numeric(design, theta):
    """(output angle (N,) rad, the loop equations, the solutions) from the numeric loop."""
    eq, guess, pick = loop_of(design)
    q = _newton(eq, guess, theta)
    return np.unwrap(pick(q)), eq, q


def numeric_extremes(design, cycle) -> tuple[float, float]:
    """Min and max output angle, refined by a bounded search on the numeric loop."""
    eq, guess, pick = loop_of(design)
    theta = np.radians(cycle.crank_deg)
    q = _newton(eq, guess, theta)
    angle = np.unwrap(pick(q))

    def at(t, k):
        sol = _newton(eq, q[k], [t])
        return float(np.unwrap(np.r_[angle[k], pick(sol)])[1])
    found = []
    for sign in (1.0, -1.0):
        k = int(np.argmax(sign * angle))
        step = theta[1] - theta[0]
        res = minimize_scalar(lambda t, s=sign, k=k: -s * at(t, k), bounds=(theta[k] - step,
                              theta[k] + step), method="bounded", options={"xatol": 1e-10})
        found.append(sign * -res.fun)
    return found[1], found[0]


def in_range(cls, name, lo=None, hi=None):
    rng = field_range(cls, name)
    return st.floats(max(rng.min, lo) if lo is not None else rng.min,
                     min(rng.max, hi) if hi is not None else rng.max)


def build(cls, **fields):
    try:
        return cls(**fields)
    except DesignError:
        assume(False)


four_bars = st.builds(lambda **k: build(FourBar, **k), ground_mm=in_range(FourBar, "ground_mm"),
                      crank_mm=in_range(FourBar, "crank_mm"),
                      coupler_mm=in_range(FourBar, "coupler_mm"),
                      rocker_mm=in_range(FourBar, "rocker_mm"), branch=st.sampled_from([1, -1]))
yokes = st.builds(lambda **k: build(ScotchYoke, **k),
                  crank_radius_mm=in_range(ScotchYoke, "crank_radius_mm"),
                  lever_arm_mm=in_range(ScotchYoke, "lever_arm_mm"))
sliders = st.builds(lambda **k: build(SliderCrank, **k),
                    crank_radius_mm=in_range(SliderCrank, "crank_radius_mm"),
                    rod_length_mm=in_range(SliderCrank, "rod_length_mm"),
                    offset_mm=in_range(SliderCrank, "offset_mm"),
                    lever_arm_mm=in_range(SliderCrank, "lever_arm_mm"))
slotted = st.builds(lambda **k: build(SlottedLever, **k),
                    crank_radius_mm=in_range(SlottedLever, "crank_radius_mm"),
                    pivot_distance_mm=in_range(SlottedLever, "pivot_distance_mm"),
                    slot_offset_mm=in_range(SlottedLever, "slot_offset_mm"))
ANY = st.one_of(four_bars, yokes, sliders, slotted)


def well_conditioned(design) -> bool:
    """Designs whose loop is not within a hair of a singular pose (where any two correct
    solvers part by more than 1e-9 from rounding alone)."""
    cycle = solve(design, samples=SAMPLES)
    t = cycle.transmission_deg
    return t is None or float(np.min(t)) > 2.0


@FAST
@given(ANY)
def test_closed_form_meets_the_numeric_loop_closure_at_every_sample(design):
    assume(well_conditioned(design))
    cycle = solve(design, samples=SAMPLES)
    theta = np.radians(cycle.crank_deg)
    angle, eq, q = numeric(design, theta)
    track = cycle.tracks[cycle.output].angle
    # a lever's slot is a line through its pivot: psi and psi + pi are the same lever
    period = 2 * math.pi if isinstance(design, FourBar) else math.pi
    gap = np.mod(track - angle + period / 2, period) - period / 2
    assert np.max(np.abs(gap)) < TOL
    # the flap angle is that angle from mid-stroke
    mid = track - np.radians(cycle.flap_deg)
    assert np.ptp(mid) < TOL


@FAST
@given(ANY)
def test_peak_to_peak_and_stroke_split_meet_the_numeric_extremes(design):
    assume(well_conditioned(design))
    cycle = solve(design, samples=SAMPLES)
    lo, hi = numeric_extremes(design, cycle)
    assert abs(math.degrees(hi - lo) - cycle.flap_pp_deg) < 1e-7
    assert cycle.summary.flap_max_deg == pytest.approx(-cycle.summary.flap_min_deg, abs=1e-9)


@FAST
@given(ANY)
def test_rates_are_the_derivatives_of_the_angles(design):
    assume(well_conditioned(design))
    n = 2000
    cycle = solve(design, samples=n)
    h = 2 * math.pi / n / cycle.design.crank_rad_s
    psi = np.radians(cycle.flap_deg)
    rate = (np.roll(psi, -1) - np.roll(psi, 1)) / (2 * h)
    acc = (np.roll(psi, -1) - 2 * psi + np.roll(psi, 1)) / h**2
    scale_v = np.max(np.abs(cycle.flap_rate_rad_s))
    scale_a = np.max(np.abs(cycle.flap_accel_rad_s2))
    assert np.max(np.abs(rate - cycle.flap_rate_rad_s)) < 1e-4 * scale_v
    assert np.max(np.abs(acc - cycle.flap_accel_rad_s2)) < 1e-3 * scale_a
    for name, track in cycle.tracks.items():      # every body's point and angle too
        step = 2 * math.pi / n
        d_point = (np.roll(track.point, -1, 0) - np.roll(track.point, 1, 0)) / (2 * step)
        scale = 1 + np.abs(track.d_point).max()
        assert np.allclose(d_point, track.d_point, atol=1e-4 * scale), name


def law_of_cosines_four_bar(d: FourBar):
    """Swing and upstroke fraction from the toggle positions, by the law of cosines alone."""
    a, b, c, g = d.crank_mm, d.coupler_mm, d.rocker_mm, d.ground_mm
    ext, fold = a + b, b - a
    angle_d = [math.acos((c * c + g * g - x * x) / (2 * c * g)) for x in (ext, fold)]
    angle_a = [math.acos((x * x + g * g - c * c) / (2 * x * g)) for x in (ext, fold)]
    swing = abs(angle_d[0] - angle_d[1])
    up = (math.pi + angle_a[1] - angle_a[0]) / (2 * math.pi)   # extended -> folded
    return math.degrees(swing), up


@FAST
@given(four_bars)
def test_four_bar_swing_and_time_ratio_follow_the_toggle_positions(design):
    swing, up = law_of_cosines_four_bar(design)
    cycle = solve(design, samples=SAMPLES)
    assert cycle.flap_pp_deg == pytest.approx(swing, abs=1e-9)
    assert cycle.upstroke_fraction == pytest.approx(up, abs=1e-12)


def test_four_bar_names_its_branch_and_both_branches_mirror():
    up, down = solve(FourBar()), solve(FourBar(branch=-1))
    assert (up.summary.branch, down.summary.branch) == ("upper", "lower")
    assert up.flap_pp_deg == pytest.approx(down.flap_pp_deg, abs=1e-12)
    # mirror image: the lower branch at -theta is the upper at theta
    assert np.allclose(up.flap_deg[1:], -down.flap_deg[:0:-1], atol=1e-9)


def test_four_bar_transmission_angle_is_the_coupler_rocker_angle_at_its_worst():
    d = FourBar()
    cycle = solve(d, samples=3600)
    a, b, c, g = d.crank_mm, d.coupler_mm, d.rocker_mm, d.ground_mm
    worst = min(math.degrees(math.acos(abs((b * b + c * c - f * f) / (2 * b * c))))
                for f in (g - a, g + a))
    assert cycle.min_transmission_deg == pytest.approx(worst, abs=1e-9)
    assert float(cycle.transmission_deg.min()) >= worst - 1e-9


@FAST
@given(yokes)
def test_scotch_yoke_strokes_are_exactly_equal(design):
    cycle = solve(design, samples=SAMPLES)
    assert cycle.upstroke_fraction == 0.5
    r, arm = design.crank_radius_mm, design.lever_arm_mm
    assert cycle.flap_pp_deg == pytest.approx(math.degrees(2 * math.atan(r / arm)), abs=1e-12)
    # equal strokes: the flap angle at theta and 180 - theta is the same
    psi = cycle.flap_deg
    k = np.arange(SAMPLES)
    assert np.allclose(psi[k], psi[(SAMPLES // 2 - k) % SAMPLES], atol=1e-12)


def test_scotch_yoke_is_the_rccc_law():
    """tan psi = tan(delta) sin theta: the prototype and a yoke with r = L1, L = L7 agree."""
    proto, yoke = solve(PRESETS["paper-prototype"]), solve(ScotchYoke())
    assert np.max(np.abs(proto.flap_deg - yoke.flap_deg)) < 1e-9


def test_slotted_lever_is_the_planar_reading():
    planar = solve(PRESETS["planar-reading"])
    lever = solve(SlottedLever())
    centred = planar.flap_deg - 0.5 * (planar.summary.flap_max_deg + planar.summary.flap_min_deg)
    assert np.max(np.abs(centred - lever.flap_deg)) < 1e-9
    assert lever.upstroke_fraction == pytest.approx(planar.summary.upstroke_fraction, abs=1e-9)


@FAST
@given(slotted)
def test_slotted_lever_swing_is_its_law(design):
    a, dist, e = design.crank_radius_mm, design.pivot_distance_mm, design.slot_offset_mm
    law = math.degrees(math.asin((a + e) / dist) + math.asin((a - e) / dist))
    assert solve(design, samples=SAMPLES).flap_pp_deg == pytest.approx(law, abs=1e-9)


@FAST
@given(sliders)
def test_slider_crank_quick_return_follows_its_dead_centres(design):
    a, l, e = design.crank_radius_mm, design.rod_length_mm, design.offset_mm
    beta = math.asin(e / (l + a)) - math.asin(e / (l - a))    # crank angle lost by the offset
    cycle = solve(design, samples=SAMPLES)
    assert cycle.upstroke_fraction == pytest.approx((math.pi + beta) / (2 * math.pi), abs=1e-12)


def test_presets_are_near_the_prototype_and_tip_speed_is_span_times_rate():
    for name, cls in MECHANISMS.items():
        cycle = solve(cls())
        assert abs(cycle.summary.flap_pp_deg - 17.95) < 0.1, name
        if name != "rccc":
            tip = np.linalg.norm(cycle.wing_tip_velocity_m_s, axis=1)
            span = cycle.design.wing_span_mm / 1e3
            assert np.allclose(tip, span * np.abs(cycle.flap_rate_rad_s), rtol=1e-12)
            dist = np.linalg.norm(cycle.wing_tip_mm[:, :2] - cycle.hinge_mm[:2], axis=1)
            assert np.allclose(dist, cycle.design.wing_span_mm)


def test_poses_carry_every_body_and_start_at_identity():
    for cls in (FourBar, ScotchYoke, SliderCrank, SlottedLever):
        cycle = solve(cls(), samples=SAMPLES)
        for name, poses in cycle.poses.items():
            assert np.allclose(poses[0], np.eye(4)), name
            track = cycle.tracks[name]
            moved = poses[:, :2, :2] @ track.point[0] + poses[:, :2, 3]
            assert np.allclose(moved, track.point, atol=1e-12), name
        # the four-bar's joints stay together: crank pin on the coupler, C on the rocker
        if cls is FourBar:
            d = cycle.design
            pin = (cycle.poses["crank"][:, :2, :2] @ [d.crank_mm, 0.0])
            start = cycle.tracks["rocker"].angle[0]
            c0 = cycle.tracks["rocker"].point[0] + d.rocker_mm * np.array(
                [math.cos(start), math.sin(start)])
            c_rocker = cycle.poses["rocker"][:, :2, :2] @ c0 + cycle.poses["rocker"][:, :2, 3]
            c_coupler = cycle.poses["coupler"][:, :2, :2] @ c0 + cycle.poses["coupler"][:, :2, 3]
            assert np.allclose(c_rocker, c_coupler, atol=1e-9)
            assert np.allclose(np.linalg.norm(c_rocker - pin, axis=1), d.coupler_mm)


# ---- rejections: a named reason and a plain sentence for everything that cannot move


@pytest.mark.parametrize("cls, fields, reason, parameter", [
    (FourBar, dict(ground_mm=20.0, coupler_mm=8.0, rocker_mm=9.0), "not-assemblable",
     "coupler_mm"),
    (FourBar, dict(ground_mm=5.0, coupler_mm=20.0, rocker_mm=9.0), "not-assemblable",
     "rocker_mm"),
    (FourBar, dict(ground_mm=1.0, crank_mm=2.0, coupler_mm=10.0, rocker_mm=10.0),
     "output-rotates", "crank_mm"),
    (FourBar, dict(ground_mm=10.0, crank_mm=2.0, coupler_mm=10.0, rocker_mm=2.0), "jams",
     "rocker_mm"),
    (FourBar, dict(rocker_mm=float("nan")), "invalid-parameter", "rocker_mm"),
    (FourBar, dict(branch=0), "invalid-parameter", "branch"),
    (ScotchYoke, dict(crank_radius_mm=3.0, lever_arm_mm=2.5), "not-assemblable",
     "lever_arm_mm"),
    (ScotchYoke, dict(lever_arm_mm=100.0), "invalid-parameter", "lever_arm_mm"),
    (SliderCrank, dict(rod_length_mm=1.5, offset_mm=0.5), "not-assemblable", "rod_length_mm"),
    (SliderCrank, dict(rod_length_mm=2.0, offset_mm=0.5), "jams", "rod_length_mm"),
    (SlottedLever, dict(pivot_distance_mm=1.2), "output-rotates", "pivot_distance_mm"),
    (SlottedLever, dict(pivot_distance_mm=2.0, slot_offset_mm=1.0), "not-assemblable",
     "pivot_distance_mm"),
    (SlottedLever, dict(crank_hz=-1.0), "invalid-parameter", "crank_hz"),
])
def test_every_rejection_has_its_reason_and_a_sentence(cls, fields, reason, parameter):
    with pytest.raises(DesignError) as info:
        cls(**fields)
    err = info.value
    assert (err.reason, err.parameter) == (reason, parameter)
    assert err.message.endswith(".") and "_mm" not in err.message


def test_four_bar_that_cannot_turn_says_where():
    d = dict(ground_mm=20.0, crank_mm=1.5, coupler_mm=8.0, rocker_mm=12.5)
    with pytest.raises(DesignError) as info:
        FourBar(**d)
    t = math.radians(info.value.crank_deg)
    f = math.hypot(1.5 * math.cos(t) - 20.0, 1.5 * math.sin(t))
    assert f == pytest.approx(8.0 + 12.5, abs=1e-9)        # coupler and rocker stretched
    assert "Grashof" in info.value.message


def test_slider_crank_that_cannot_turn_says_where():
    with pytest.raises(DesignError) as info:
        SliderCrank(crank_radius_mm=3.0, rod_length_mm=2.5, offset_mm=1.0)
    t = math.radians(info.value.crank_deg)
    assert abs(1.0 - 3.0 * math.sin(t)) == pytest.approx(2.5, abs=1e-9)


def test_designs_are_frozen_presets_with_replace():
    for name, cls in MECHANISMS.items():
        d = cls()
        with pytest.raises(AttributeError):
            d.crank_hz = 10.0
        assert d.replace(crank_hz=20.0).crank_hz == 20.0 and d.crank_hz == 38.0, name
    with pytest.raises(DesignError):
        FourBar().replace(rocker_mm=-1.0)


def test_every_field_has_a_sentence_and_a_range_or_choices():
    from app.kinematics.mechanisms import field_docs
    from app.kinematics.mechanisms.common import field_choices

    for name, cls in MECHANISMS.items():
        if name == "rccc":
            continue
        docs = field_docs(cls)
        for f in cls.__dataclass_fields__:
            assert docs.get(f, "").endswith(")") or docs.get(f, "").endswith("."), (name, f)
            assert field_range(cls, f) is not None or field_choices(cls, f), (name, f)
