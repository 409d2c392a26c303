"""The force routes and exports: POST /api/forces, lift synthesis, force maps, CSV/JSON."""

from __future__ import annotations

import csv
import io
import json

import numpy as np
import pytest
from fastapi.testclient import TestClient
from hypothesis import given, settings
from test_api_fuzz import check, design_bodies, send
from web_helpers import wait_for

from app.export.report import forces_to_dict
from app.forces import solve_forces
from app.forces.sweep import force_sweep
from app.forces.synthesis import synthesize_lift
from app.kinematics import PRESETS, solve
from app.rooms import Room
from app.web import create_app

PROTOTYPE = PRESETS["paper-prototype"]
XY = {"x_param": "crank_hz", "y_param": "wing_chord_mm"}


def test_forces_of_the_prototype_are_solve_forces(client):
    body = client.post("/api/forces", json={}).json()
    expected = json.loads(json.dumps(forces_to_dict(solve_forces(PROTOTYPE))))
    assert body == expected
    assert 0.02 < body["summary"]["lift_to_weight"] < 0.05
    assert set(body["reactions"]) == {"crank", "c1", "c2", "c3"}
    assert np.shape(body["reactions"]["c2"]["force_n"]) == (360, 3)
    assert len(body["arrays"]["motor_torque_n_m"]) == 360
    assert {w["code"] for w in body["warnings"]} == {"quasi-steady-validity"}


def test_forces_take_the_body_of_solve(client):
    body = client.post("/api/forces", json={"preset": "figure-eight", "samples": 48,
                                            "arrays": False, "wing_pitch_deg": 30.0}).json()
    expected = solve_forces(PRESETS["figure-eight"].replace(wing_pitch_deg=30.0), 48)
    assert body["samples"] == 48 and "arrays" not in body and "reactions" not in body
    assert body["summary"]["lift_to_weight"] == pytest.approx(expected.summary.lift_to_weight)
    assert body["design"]["wing_pitch_deg"] == 30.0


@pytest.mark.parametrize("payload", [
    {"hinge_angle_deg": 5}, {"preset": "table-1-literal"}, {"crank_radius_mm": 99},
    {"vehicle_mass_g": 0.0}, {"part_density_g_cm3": "heavy"}, {"samples": 3},
    {"wing_pitch_deg": float("nan")}, {"colour": "red"}, {"stroke_limit_mm": 0.5},
])
def test_rejections_are_those_of_solve(client, payload):
    text = json.dumps(payload).replace("NaN", "1e999")
    forces = client.post("/api/forces", content=text,
                         headers={"content-type": "application/json"})
    kin = client.post("/api/solve", content=text, headers={"content-type": "application/json"})
    assert forces.status_code == kin.status_code == 422
    assert forces.json() == kin.json()


@pytest.fixture(scope="module")
def fuzz_client():
    with TestClient(create_app(Room(PROTOTYPE, samples=32)),
                    raise_server_exceptions=False, base_url="http://127.0.0.1") as c:
        yield c


@settings(max_examples=40)
@given(body=design_bodies)
def test_any_body_gets_the_answer_solve_gets(fuzz_client, body):
    body = {**body, "arrays": False} if isinstance(body, dict) else body
    forces = send(fuzz_client, "POST", "/api/forces", body)
    kin = send(fuzz_client, "POST", "/api/solve", body)
    check(forces)
    assert forces.status_code == kin.status_code
    if kin.status_code == 422:
        assert forces.json() == kin.json()


def test_lift_synthesis_says_what_hover_takes(client):
    body = client.post("/api/forces/synthesize", json={}).json()
    expected = synthesize_lift(PROTOTYPE, 1.0, "crank_hz")
    assert body["value"] == pytest.approx(expected.value) and 200 < body["value"] < 240
    assert body["in_range"] is False and body["design"] is None and "100 Hz" in body["note"]
    amplitude = client.post("/api/forces/synthesize",
                            json={"parameter": "rod_length_mm",
                                  "target_lift_to_weight": 0.05}).json()
    assert amplitude["in_range"] and amplitude["lift_to_weight"] == pytest.approx(0.05)
    assert amplitude["design"]["rod_length_mm"] == pytest.approx(amplitude["value"])


def test_lift_synthesis_rejections(client):
    bad = client.post("/api/forces/synthesize", json={"parameter": "branch"})
    assert bad.status_code == 422 and bad.json()["reason"] == "invalid-parameter"
    table = client.post("/api/forces/synthesize", json={"preset": "table-1-literal"})
    assert table.status_code == 422 and table.json()["reason"] == "no-flapping"
    zero = client.post("/api/forces/synthesize", json={"target_lift_to_weight": 0})
    assert zero.status_code == 422 and zero.json()["parameter"] == "target_lift_to_weight"


def test_sweep_with_forces_is_force_sweep(client):
    xs, ys = [10.0, 50.0, 90.0], [5.0, 20.0]
    body = client.post("/api/sweep", json={**XY, "x_values": xs, "y_values": ys,
                                           "forces": True, "samples": 24}).json()
    expected = json.loads(json.dumps(force_sweep(PROTOTYPE, "crank_hz", xs, "wing_chord_mm",
                                                 ys, 24).as_dict()))
    for name in ("lift_to_weight", "motor_torque_peak_mn_m", "motor_power_mean_mw",
                 "flap_pp_deg", "reason"):
        assert body[name] == expected[name], name
    plain = client.post("/api/sweep", json={**XY, "x_values": xs, "y_values": ys}).json()
    assert "lift_to_weight" not in plain


def test_force_sweep_job_reports_the_same_map(client):
    start = client.post("/api/sweeps", json={**XY, "nx": 4, "ny": 3, "forces": True}).json()
    job = wait_for(lambda: (j := client.get(f"/api/sweeps/{start['id']}").json())["state"]
                   in ("done", "failed", "cancelled") and j, "the job to finish", 30)
    assert job["state"] == "done"
    result = job["result"]
    assert np.shape(result["lift_to_weight"]) == (3, 4)
    assert result["marker"] == {"x": 38.0, "y": 20.0}


def test_exports_carry_the_forces(client, shared):
    csv_text = client.get("/api/export/cycle.csv?samples=24").text
    rows = list(csv.DictReader(io.StringIO(csv_text)))
    forces = solve_forces(shared.design, 24)
    assert len(rows) == 24
    assert np.allclose([float(r["motor_torque_n_m"]) for r in rows], forces.motor_torque_n_m,
                       rtol=1e-9, atol=0)
    assert np.allclose([float(r["c3_force_n_z"]) for r in rows],
                       forces.reactions["c3"].force_n[:, 2], rtol=1e-9, atol=1e-20)
    kinematic = [name for name in rows[0] if name in ("flap_deg", "wing_tip_mm_x")]
    assert kinematic == ["flap_deg", "wing_tip_mm_x"]
    doc = client.get("/api/export/cycle.json?samples=24").json()
    assert doc["summary"] == json.loads(json.dumps(solve(shared.design, 24).summary.as_dict()))
    assert doc["forces"]["summary"]["lift_to_weight"] == pytest.approx(
        forces.summary.lift_to_weight)


def test_landing_page_names_the_force_routes(client):
    page = client.get("/about").text
    for text in ("/api/forces", "/api/forces/synthesize", '"forces": true'):
        assert text in page
    paths = client.get("/openapi.json").json()["paths"]
    assert {"/api/forces", "/api/forces/synthesize"} <= set(paths)
