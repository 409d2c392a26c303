"""The analysis routes: sweep maps (now and as background jobs), amplitude synthesis, the
serial-chain Jacobian. Each answer is compared with what the core gives for the same design."""

from __future__ import annotations

import threading

import numpy as np
import pytest
from web_helpers import assert_reason, wait_for

from app.kinematics import PRESETS, solve
from app.kinematics.analysis import jacobian_at, synthesize
from app.kinematics.sweep import sweep
from app.web.api import sweep as sweep_api
from app.web.heavy import WORKERS, Busy
from app.web.jobs import MAX_ACTIVE, MAX_JOBS, SweepService

PROTOTYPE = PRESETS["paper-prototype"]
XY = {"x_param": "crank_radius_mm", "y_param": "rod_length_mm"}


def nulls_as_nan(rows) -> np.ndarray:
    return np.array([[np.nan if v is None else v for v in row] for row in rows], dtype=float)


# ---------------------------------------------------------------- POST /api/sweep


def test_sweep_cells_are_the_cores_sweep_with_the_design_marked(client):
    xs, ys = [0.5, 1.5, 4.0, 4.9], [3.0, 9.6, 25.0]
    body = client.post("/api/sweep", json={**XY, "x_values": xs, "y_values": ys}).json()
    expected = sweep(PROTOTYPE, "crank_radius_mm", xs, "rod_length_mm", ys).as_dict()
    assert body["x_values"] == xs and body["y_values"] == ys and body["samples"] == 36
    assert body["reason"] == expected["reason"]
    assert {"", "invalid-parameter"} <= {r for row in body["reason"] for r in row}
    np.testing.assert_array_equal(nulls_as_nan(body["flap_pp_deg"]),
                                  nulls_as_nan(expected["flap_pp_deg"]))
    np.testing.assert_array_equal(nulls_as_nan(body["wing_tip_speed_max_m_s"]),
                                  nulls_as_nan(expected["wing_tip_speed_max_m_s"]))
    assert body["marker"] == {"x": 1.5, "y": PROTOTYPE.rod_length_mm}


def test_sweep_cell_of_the_design_itself_is_what_solve_gives(client):
    body = client.post("/api/sweep", json={**XY, "x_values": [1.5],
                                           "y_values": [PROTOTYPE.rod_length_mm]}).json()
    assert body["flap_pp_deg"][0][0] == pytest.approx(solve(PROTOTYPE, 36).summary.flap_pp_deg,
                                                      abs=1e-9)


def test_sweep_ranges_default_to_the_parameters_whole_range(client):
    body = client.post("/api/sweep", json={**XY, "nx": 3, "y_min": 5.0, "y_max": 6.0,
                                           "ny": 2}).json()
    assert body["x_values"] == [0.2, 2.6, 5.0] and body["y_values"] == [5.0, 6.0]
    assert np.shape(body["flap_pp_deg"]) == (2, 3)
    default = client.post("/api/sweep", json=XY).json()
    assert np.shape(default["reason"]) == (41, 41)


def test_sweep_preset_and_shared_bases(client, shared):
    base = client.post("/api/sweep", json={**XY, "nx": 2, "ny": 2, "preset": "figure-eight"})
    assert base.json()["base"] == PRESETS["figure-eight"].as_dict()
    shared.propose(crank_radius_mm=2.0)
    from_shared = client.post("/api/sweep", json={**XY, "nx": 2, "ny": 2, "from_shared": True})
    assert from_shared.json()["marker"]["x"] == 2.0
    plain = client.post("/api/sweep", json={**XY, "nx": 2, "ny": 2}).json()
    assert plain["marker"]["x"] == 1.5             # like /api/solve: the paper prototype
    assert_reason(client.post("/api/sweep", json={**XY, "preset": "figure-eight",
                                                  "from_shared": True}),
                  422, "invalid-parameter", "from_shared")


@pytest.mark.parametrize("extra, parameter", [
    ({"nx": 201}, "nx"), ({"ny": 0}, "ny"), ({"nx": 2.5}, "nx"),
    ({"x_values": list(np.linspace(1, 2, 201))}, "x_values"), ({"x_values": []}, "x_values"),
    ({"samples": 7}, "samples"), ({"samples": 73}, "samples"),
    ({"x_values": [1.0], "nx": 3}, "x_values"), ({"x_min": 3.0, "x_max": 2.0}, "x_max"),
    ({"x_param": "reading"}, "x_param"), ({"y_param": "crank_radius_mm"}, "y_param"),
    ({"x_values": ["a"]}, "x_values"), ({"colour": 1}, "colour"),
])
def test_sweep_bounds_and_bad_grids_are_422(client, extra, parameter):
    assert_reason(client.post("/api/sweep", json={**XY, **extra}), 422, "invalid-parameter",
                  parameter)


def test_sweep_refuses_non_finite_values(client):
    content = '{"x_param": "crank_radius_mm", "y_param": "rod_length_mm", "x_values": [NaN]}'
    assert_reason(client.post("/api/sweep", content=content,
                              headers={"content-type": "application/json"}),
                  422, "invalid-parameter", "x_values")


@pytest.mark.parametrize("samples", [8, 72])
def test_sweep_samples_at_the_bounds(client, samples):
    body = client.post("/api/sweep", json={**XY, "nx": 2, "ny": 2, "samples": samples}).json()
    assert body["samples"] == samples


def test_sweep_bounds_are_stated_in_the_schema(client):
    schema = client.get("/openapi.json").json()["components"]["schemas"]["SweepRequest"]
    props = schema["properties"]
    assert props["samples"]["minimum"] == 8 and props["samples"]["maximum"] == 72
    nx = next(s for s in props["nx"]["anyOf"] if s.get("type") == "integer")
    assert nx["maximum"] == 200
    values = next(s for s in props["x_values"]["anyOf"] if s.get("type") == "array")
    assert values["maxItems"] == 200
    assert "40000" in schema["description"]


# ---------------------------------------------------------------- background sweep jobs


def poll(client, job_id: str, timeout: float = 30.0) -> list[dict]:
    """Every state the job reports until it is over."""
    seen: list[dict] = []

    def over() -> bool:
        seen.append(client.get(f"/api/sweeps/{job_id}").json())
        return seen[-1]["state"] not in ("queued", "running")

    wait_for(over, f"job {job_id} to finish", timeout)
    return seen


def test_sweep_job_reports_progress_then_the_same_map(client):
    body = {**XY, "nx": 120, "ny": 60}
    started = client.post("/api/sweeps", json=body).json()
    assert started["state"] in ("queued", "running") and started["total"] == 7200
    states = poll(client, started["id"])
    done = [s["done"] for s in states]
    assert done == sorted(done) and states[-1]["state"] == "done" and done[-1] == 7200
    now = client.post("/api/sweep", json=body).json()
    assert states[-1]["result"] == now
    assert "result" not in states[0] or states[0]["state"] == "done"


def test_unknown_sweep_job_is_404(client):
    assert_reason(client.get("/api/sweeps/0123456789abcdef"), 404, "not-found", "job_id")


def test_invalid_sweep_job_is_422_at_once(client):
    assert_reason(client.post("/api/sweeps", json={**XY, "nx": 500}), 422,
                  "invalid-parameter", "nx")


@pytest.fixture
def blocked_sweeps(monkeypatch):
    """Sweeps through the API wait for `release` (after reporting some progress)."""
    release = threading.Event()

    def slow_sweep(design, x_param, xs, y_param, ys, samples, progress=None):
        if progress is not None:
            progress(1, len(xs) * len(ys))
        release.wait(20)
        return sweep(design, x_param, xs, y_param, ys, samples)

    monkeypatch.setattr(sweep_api, "sweep", slow_sweep)
    yield release
    release.set()


def test_third_sweep_job_is_429_busy_while_two_are_active(client, blocked_sweeps):
    ids = [client.post("/api/sweeps", json={**XY, "nx": 2, "ny": 2}).json()["id"]
           for _ in range(MAX_ACTIVE)]
    assert_reason(client.post("/api/sweeps", json={**XY, "nx": 2, "ny": 2}), 429, "busy")
    running = min(WORKERS, MAX_ACTIVE)      # the others wait in the heavy pool's queue
    wait_for(lambda: sum(client.get(f"/api/sweeps/{i}").json()["done"] == 1 for i in ids)
             >= running, "the running jobs to report progress", 10)
    states = sorted(client.get(f"/api/sweeps/{i}").json()["state"] for i in ids)
    assert states == ["queued"] * (MAX_ACTIVE - running) + ["running"] * running
    blocked_sweeps.set()
    assert all(poll(client, i)[-1]["state"] == "done" for i in ids)
    assert client.post("/api/sweeps", json={**XY, "nx": 2, "ny": 2}).status_code == 200


def test_job_table_keeps_the_newest_jobs_only():
    service = SweepService()
    try:
        ids = []
        for _ in range(MAX_JOBS + 3):
            job = service.submit(lambda progress: "map", total=1)
            wait_for(lambda job=job: not job.active, "the job to finish", 10)
            ids.append(job.id)
        assert [service.get(i) is not None for i in ids] == [False] * 3 + [True] * MAX_JOBS
    finally:
        service.close()


def test_closed_service_cancels_running_jobs_at_their_next_block():
    service, gate = SweepService(), threading.Event()

    def work(progress):
        gate.wait(10)
        progress(1, 2)
        return "never"

    job = service.submit(work, total=2)
    service.close()
    gate.set()
    wait_for(lambda: not job.active, "the job to stop", 10)
    assert job.state == "cancelled" and job.result is None
    with pytest.raises(Busy):
        service.submit(work, total=2)


# ---------------------------------------------------------------- POST /api/synthesize


def test_synthesize_proposes_without_applying(client, shared):
    body = client.post("/api/synthesize", json={"target_pp_deg": 20.0}).json()
    expected = synthesize(PROTOTYPE, 20.0)
    assert body["parameter"] == "rod_length_mm" and body["method"] == "exact"
    assert body["value"] == expected.value and body["design"] == expected.design.as_dict()
    assert body["flap_pp_deg"] == pytest.approx(20.0, abs=1e-9)
    assert body["applied"] is False and shared.design == PROTOTYPE
    assert body["generation"] == 0


def test_synthesize_apply_makes_it_the_shared_design(client, shared):
    heard = []
    shared.subscribe(heard.append)
    body = client.post("/api/synthesize", json={"target_pp_deg": 15.0,
                                                "parameter": "crank_radius_mm",
                                                "apply": True}).json()
    assert body["applied"] is True and body["generation"] == 1
    assert shared.design.crank_radius_mm == body["value"]
    assert solve(shared.design).summary.flap_pp_deg == pytest.approx(15.0, abs=1e-9)
    assert [s.source for s in heard] == ["synthesis"]


def test_synthesize_with_a_hinge_angle(client):
    body = client.post("/api/synthesize", json={"target_pp_deg": 30.0, "hinge_angle_deg": 60.0,
                                                "stroke_limit_mm": 10.0}).json()
    assert body["design"]["hinge_angle_deg"] == 60.0
    assert body["flap_pp_deg"] == pytest.approx(30.0, abs=1e-9)


def test_unreachable_target_is_422_with_the_cores_reason(client, shared):
    body = assert_reason(client.post("/api/synthesize", json={"target_pp_deg": 30.0,
                                                              "apply": True}),
                         422, "stroke-exceeded", "stroke_limit_mm")
    assert "30 deg" in body["message"] and shared.design == PROTOTYPE


@pytest.mark.parametrize("extra, parameter", [
    ({"target_pp_deg": 0.0}, "target_pp_deg"), ({"target_pp_deg": 180.0}, "target_pp_deg"),
    ({"target_pp_deg": 20.0, "parameter": "wing_span_mm"}, "parameter"),
    ({"target_pp_deg": 20.0, "apply": "yes"}, "apply"), ({}, "target_pp_deg"),
])
def test_synthesize_bad_input_is_422(client, extra, parameter):
    assert_reason(client.post("/api/synthesize", json=extra), 422, "invalid-parameter",
                  parameter)


# ---------------------------------------------------------------- /api/jacobian


def assert_same_report(body: dict, design, crank_deg: float) -> None:
    expected = jacobian_at(design, crank_deg).as_dict()
    np.testing.assert_allclose(body.pop("jacobian"), expected.pop("jacobian"), atol=1e-12)
    assert body == pytest.approx(expected, abs=1e-12)


def test_jacobian_of_the_shared_design(client, shared):
    shared.propose(crank_radius_mm=2.0)
    body = client.get("/api/jacobian", params={"crank_deg": 42.0}).json()
    assert np.shape(body["jacobian"]) == (6, 4) and body["manipulability"] > 0
    assert body["crank_deg"] == 42.0
    assert_same_report(body, shared.design, 42.0)


def test_jacobian_of_a_given_design(client, shared):
    body = client.post("/api/jacobian", json={"preset": "figure-eight", "crank_deg": 90.0})
    assert_same_report(body.json(), PRESETS["figure-eight"], 90.0)
    shared.propose(crank_radius_mm=2.0)
    mine = client.post("/api/jacobian", json={"from_shared": True, "crank_deg": 90.0}).json()
    assert_same_report(mine, shared.design, 90.0)
    other = client.post("/api/jacobian", json={"crank_deg": 90.0}).json()
    assert other["velocity_ratio"] != mine["velocity_ratio"]      # prototype vs shared


@pytest.mark.parametrize("crank", [-1.0, 360.5])
def test_jacobian_crank_angle_is_bounded(client, crank):
    assert_reason(client.get("/api/jacobian", params={"crank_deg": crank}), 422,
                  "invalid-parameter", "crank_deg")
    assert_reason(client.post("/api/jacobian", json={"crank_deg": crank}), 422,
                  "invalid-parameter", "crank_deg")


def test_jacobian_of_a_rejected_design_is_422(client):
    assert_reason(client.post("/api/jacobian", json={"hinge_angle_deg": 5.0}), 422,
                  "output-rotates")
