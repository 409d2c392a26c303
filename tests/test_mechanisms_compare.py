"""Synthesis to a common target, the planar forces, the comparison table, its lesson, and the
API and exports that serve it."""

from __future__ import annotations

import csv
import io
import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.comparison.dynamics import joints_of, solve_mechanism_forces
from app.comparison.table import COLUMNS, compare
from app.forces.aero import RHO_AIR, coefficients
from app.kinematics import MECHANISMS, DesignError, solve
from app.kinematics.mechanisms import FourBar, ScotchYoke
from app.kinematics.mechanisms.sizing import (
    PROTOTYPE_PP_DEG,
    SIZED_BY,
    amplitude_spread,
    size_to,
)
from app.meshes.mechanisms import mechanism_parts, prototype_wing_root_mm

PLANAR = [n for n in MECHANISMS if n != "rccc"]


@settings(max_examples=12, deadline=None)
@given(st.sampled_from(list(MECHANISMS)), st.floats(8.0, 40.0))
def test_synthesis_reaches_the_target_within_a_hundredth(name, target):
    sizing = size_to(name, target)
    cycle = solve(sizing.design)
    if sizing.reached:
        assert abs(cycle.summary.flap_pp_deg - target) < 0.01
        # only the named dimension moved
        preset = MECHANISMS[name]()
        changed = {k for k, v in sizing.design.as_dict().items() if preset.as_dict()[k] != v}
        assert changed <= {SIZED_BY[name]}
    else:
        lo, hi = sizing.reach_deg
        assert not lo <= target <= hi and str(round(target, 2)) in sizing.note


def test_every_mechanism_reaches_the_prototype_and_says_when_it_cannot():
    for name in MECHANISMS:
        assert abs(solve(size_to(name).design).summary.flap_pp_deg - PROTOTYPE_PP_DEG) < 0.01
    far = size_to("rccc", 110.0)
    assert not far.reached and "cannot reach 110.00 deg" in far.note
    with pytest.raises(DesignError) as info:
        size_to("four-bar", 500.0)
    assert info.value.reason == "invalid-parameter" and info.value.parameter == "target_pp_deg"


def test_spread_is_ten_thousand_samples_around_the_nominal():
    for name in MECHANISMS:
        s = amplitude_spread(name, size_to(name).design)
        assert s.samples == 10_000 and s.rejected_share == 0.0
        assert s.p5_deg < PROTOTYPE_PP_DEG < s.p95_deg
        assert s.p95_deg - s.p5_deg < 2.0
    # the Scotch yoke's spread by hand: 2 atan(r / L) at the same draws
    rng = np.random.default_rng(18)
    r = 1.5 + rng.uniform(-0.05, 0.05, 10_000)
    arm = 9.5 + rng.uniform(-0.05, 0.05, 10_000)
    pp = np.degrees(2 * np.arctan(r / arm))
    s = amplitude_spread("scotch-yoke", ScotchYoke())
    assert s.p5_deg == pytest.approx(np.percentile(pp, 5), abs=1e-12)


def test_planar_mobility_is_one():
    """Kutzbach in the plane: 3 (n - 1) - 2 (pins, blocks) - 1 (pins in slots) = 1."""
    for name in PLANAR:
        cycle = solve(MECHANISMS[name]())
        joints = joints_of(cycle)
        lower = sum(j.kind in ("R", "P") for j in joints)
        higher = sum(j.kind == "slot" for j in joints)
        assert 3 * len(cycle.tracks) - 2 * lower - higher == 1, name


@pytest.mark.parametrize("name", PLANAR)
def test_motor_power_is_the_power_balance(name):
    forces = solve_mechanism_forces(solve(MECHANISMS[name](), samples=720))
    balance = forces.kinetic_power_w + forces.aero_power_w
    peak = np.max(np.abs(forces.motor_power_w))
    assert np.max(np.abs(forces.motor_power_w - balance)) < 1e-6 * peak
    assert forces.residual < 1e-12
    # kinetic energy is periodic: the mean motor power is the mean power into the air
    assert np.mean(forces.motor_power_w) == pytest.approx(np.mean(forces.aero_power_w),
                                                          rel=1e-6)


def test_mean_lift_is_the_closed_form_for_a_sine_stroke():
    """The yoke's stroke is close to psi0 sin(omega t); the blade-element lift follows the
    mean of psi_rate^2 exactly."""
    cycle = solve(ScotchYoke(), samples=720)
    forces = solve_mechanism_forces(cycle)
    d = cycle.design
    r0, big_r, c = prototype_wing_root_mm() * 1e-3, d.wing_span_mm * 1e-3, d.wing_chord_mm * 1e-3
    k2 = c * (big_r**3 - r0**3) / 3
    c_lift, _ = coefficients(d.wing_pitch_deg)
    expected = 0.5 * RHO_AIR * c_lift * k2 * np.mean(cycle.flap_rate_rad_s**2)
    assert np.mean(forces.lift_n) == pytest.approx(expected, rel=1e-12)


def test_wing_mass_is_the_plate_and_every_part_is_a_volume():
    for name in PLANAR:
        cycle = solve(MECHANISMS[name]())
        forces = solve_mechanism_forces(cycle)
        d = cycle.design
        area = (d.wing_span_mm - prototype_wing_root_mm()) * d.wing_chord_mm
        assert forces.wing_mass_kg == pytest.approx(d.wing_areal_density_g_m2 * area * 1e-9)
        for part in mechanism_parts(cycle).values():
            assert part.mesh.is_volume


def test_parts_move_with_their_bodies_and_stay_joined():
    """The four-bar's coupler and rocker parts meet at C all turn long."""
    cycle = solve(FourBar(), samples=36)
    parts = mechanism_parts(cycle)

    def posed(name, k):
        pose = cycle.poses[parts[name].body][k]
        return parts[name].vertices @ pose[:3, :3].T + pose[:3, 3]
    for k in range(0, 36, 6):
        coupler, rocker = posed("coupler", k), posed("rocker", k)
        gaps = np.linalg.norm(coupler[:, None, :2] - rocker[None, :, :2], axis=-1)
        assert gaps.min() < 0.5      # the shared pin overlaps


@pytest.fixture(scope="module")
def table():
    return compare(PROTOTYPE_PP_DEG)


def test_table_has_one_full_row_per_mechanism(table):
    assert [r["mechanism"] for r in table.rows] == list(MECHANISMS)
    for row in table.rows:
        assert set(COLUMNS) <= set(row)
        assert abs(row["flap_pp_deg"] - PROTOTYPE_PP_DEG) < 0.01
        assert row["spread_p5_deg"] < row["flap_pp_deg"] < row["spread_p95_deg"]
        assert 0 < row["envelope_x_mm"] < 60 and row["moving_mass_mg"] > 19
    by = {r["mechanism"]: r for r in table.rows}
    assert by["scotch-yoke"]["upstroke_fraction"] == 0.5
    assert by["rccc"]["min_transmission_deg"] is None
    assert by["rccc"]["joints"] == {"R": 1, "C": 3}
    assert by["four-bar"]["joints"] == {"R": 4}


def test_lesson_says_only_what_the_numbers_show(table):
    text = " ".join(table.lesson)
    by = {r["mechanism"]: r for r in table.rows}
    lightest = min(table.rows, key=lambda r: r["moving_mass_mg"])
    assert f"lightest {lightest['title']}" in text
    assert ("'lighter' holds" in text) == (lightest["mechanism"] == "rccc")
    fewest = min(r["links"] for r in table.rows)
    assert ("'Minimal components' holds" in text) == (by["rccc"]["links"] == fewest)
    for row in table.rows:                   # every quick return is named with its split
        if abs(row["upstroke_fraction"] - 0.5) >= 0.005:
            assert f"{row['title']} {100 * row['upstroke_fraction']:.1f}/" in text
    worst = min((r for r in table.rows if r["min_transmission_deg"] is not None),
                key=lambda r: r["min_transmission_deg"])
    assert f"{worst['title']} {worst['min_transmission_deg']:.1f} deg" in text


def test_compare_api_is_the_core_table(client, table):
    body = client.post("/api/compare", json={"target_pp_deg": PROTOTYPE_PP_DEG}).json()
    assert body == json.loads(json.dumps(table.as_dict()))
    assert len(body["mechanisms"]) == 5


def test_compare_api_resizes_to_its_target(client):
    body = client.post("/api/compare", json={"target_pp_deg": 30.0}).json()
    for row in body["mechanisms"]:
        if row["reached"]:
            assert abs(row["flap_pp_deg"] - 30.0) < 0.01
        else:
            assert "cannot reach 30.00 deg" in row["note"]


@pytest.mark.parametrize("bad", [0.5, 121, "many", None, "inf", -1e308])
def test_compare_api_rejects_a_target_out_of_bounds(client, bad):
    answer = client.post("/api/compare", json={"target_pp_deg": bad})
    assert answer.status_code == 422
    assert answer.json()["reason"] == "invalid-parameter"
    assert answer.json()["parameter"] == "target_pp_deg"


def test_compare_api_refuses_unknown_fields(client):
    answer = client.post("/api/compare", json={"target": 20})
    assert answer.status_code == 422 and answer.json()["parameter"] == "target"


def test_exports_are_the_same_table(client, table):
    csv_answer = client.get("/api/export/compare.csv",
                            params={"target_pp_deg": PROTOTYPE_PP_DEG})
    assert csv_answer.status_code == 200 and "attachment" in csv_answer.headers[
        "content-disposition"]
    rows = list(csv.DictReader(io.StringIO(csv_answer.text)))
    assert [r["mechanism"] for r in rows] == list(MECHANISMS)
    for got, row in zip(rows, table.rows):
        assert float(got["flap_pp_deg"]) == pytest.approx(row["flap_pp_deg"], rel=1e-12)
        assert float(got["motor_torque_peak_mn_m"]) == row["motor_torque_peak_mn_m"]
    as_json = client.get("/api/export/compare.json").json()
    assert as_json == json.loads(json.dumps(table.as_dict()))
    assert client.get("/api/export/compare.csv", params={"target_pp_deg": 0}).status_code == 422
