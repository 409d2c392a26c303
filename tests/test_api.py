"""The REST API and pages, route by route, with FastAPI's TestClient (no viewer running)."""

from __future__ import annotations

import io
import json
import math

import pytest
import trimesh
from web_helpers import assert_reason

from app.export.report import cycle_csv
from app.kinematics import PRESETS, parameter_names, parameter_range, parameter_words, solve
from app.meshes import mechanism_scene, part_meshes

PROTOTYPE = PRESETS["paper-prototype"]


# ---------------------------------------------------------------- service and presets


def test_health(client, shared):
    body = client.get("/api/health").json()
    assert body["status"] == "ok" and body["generation"] == shared.snapshot.generation


def test_presets_list_every_preset_with_its_design(client):
    body = client.get("/api/presets").json()
    assert [p["name"] for p in body] == list(PRESETS)
    for p in body:
        assert p["description"] and p["design"] == PRESETS[p["name"]].as_dict()


# ---------------------------------------------------------------- the shared design


def test_get_design_is_the_shared_one(client, shared):
    body = client.get("/api/design").json()
    assert body["design"] == shared.design.as_dict()
    assert body["summary"]["flap_pp_deg"] == pytest.approx(17.945, abs=5e-4)
    assert body["share_path"] == "/share?preset=paper-prototype"


def test_put_partial_design_goes_through_shared_design_and_notifies(client, shared):
    heard = []
    shared.subscribe(heard.append)
    body = client.put("/api/design", json={"crank_radius_mm": 2.0}).json()
    assert shared.design == PROTOTYPE.replace(crank_radius_mm=2.0)
    assert body["generation"] == 1 and body["source"] == "api"
    assert [s.design for s in heard] == [shared.design]
    assert body["summary"]["flap_pp_deg"] == pytest.approx(
        2 * math.degrees(math.asin(2.0 / PROTOTYPE.rod_length_mm)))


def test_put_full_design_round_trips_and_preset_is_a_base(client, shared):
    full = client.get("/api/design").json()["design"] | {"wing_span_mm": 40.0}
    assert client.put("/api/design", json=full).status_code == 200
    assert shared.design == PROTOTYPE.replace(wing_span_mm=40.0)
    client.put("/api/design", json={"preset": "figure-eight", "branch": -1})
    assert shared.design == PRESETS["figure-eight"].replace(branch=-1)


def test_put_rejected_design_is_422_with_reason_and_keeps_the_design(client, shared):
    before = shared.snapshot
    body = assert_reason(client.put("/api/design", json={"hinge_angle_deg": 5.0}), 422,
                         "output-rotates", "hinge_angle_deg")
    assert "tilt" in body["message"]
    assert shared.snapshot is before


@pytest.mark.parametrize("body, parameter", [
    ({"crank_radius_mm": 99}, "crank_radius_mm"),
    ({"crank_radius_mm": "2"}, "crank_radius_mm"),
    ({"crank_radius_mm": True}, "crank_radius_mm"),
    ({"crank_radius_mm": None}, "crank_radius_mm"),
    ({"reading": "curved"}, "reading"),
    ({"branch": 2}, "branch"),
    ({"preset": "nope"}, "preset"),
    ({"wingspan": 3}, "wingspan"),
])
def test_put_invalid_field_is_422_invalid_parameter(client, shared, body, parameter):
    msg = assert_reason(client.put("/api/design", json=body), 422, "invalid-parameter",
                        parameter)["message"]
    assert parameter_words(parameter) in msg          # in words: "crank radius"
    assert shared.snapshot.generation == 0


def test_out_of_range_message_names_the_bounds_and_unit(client):
    body = client.put("/api/design", json={"crank_radius_mm": 9}).json()
    assert body["message"] == "The crank radius must be a number from 0.2 to 5 mm, not 9."


@pytest.mark.parametrize("content", [b"{", b"[1, 2]", b'"text"', b""])
def test_put_malformed_body_is_422_invalid_request(client, content):
    response = client.put("/api/design", content=content,
                          headers={"content-type": "application/json"})
    assert_reason(response, 422, "invalid-request")


def test_rod_shorter_than_crank_is_rejected_by_the_core(client):
    assert_reason(client.put("/api/design", json={"crank_radius_mm": 3, "rod_length_mm": 2.5}),
                  422, "invalid-parameter", "rod_length_mm")


# ---------------------------------------------------------------- solve


def test_solve_gives_the_paper_prototype_cycle(client):
    body = client.post("/api/solve", json={"samples": 90}).json()
    assert body["summary"]["flap_pp_deg"] == pytest.approx(17.945, abs=5e-4)
    assert body["samples"] == 90 and len(body["arrays"]["flap_deg"]) == 90
    assert set(body["joint_axes"]) == {"crank", "c1", "c2", "c3"}
    assert len(body["poses"]["frame"]) == 90 and body["warnings"] == []


def test_solve_is_app_report_cycle_to_dict(client):
    from app.export.report import cycle_to_dict

    body = client.post("/api/solve", json={"preset": "quick-return", "samples": 16}).json()
    assert body == json.loads(json.dumps(cycle_to_dict(solve(PRESETS["quick-return"], 16))))


def test_solve_does_not_touch_the_shared_design(client, shared):
    client.post("/api/solve", json={"crank_radius_mm": 2.0, "arrays": False})
    assert shared.design == PROTOTYPE and shared.snapshot.generation == 0


def test_solve_without_arrays_is_summary_only(client):
    body = client.post("/api/solve", json={"arrays": False}).json()
    assert "arrays" not in body and "poses" not in body and body["summary"]


@pytest.mark.parametrize("samples", [7, 20_001, 8.5, "360", True])
def test_solve_samples_are_bounded(client, samples):
    assert_reason(client.post("/api/solve", json={"samples": samples}), 422,
                  "invalid-parameter", "samples")


@pytest.mark.parametrize("samples", [8, 20_000])
def test_solve_samples_at_the_bounds(client, samples):
    body = client.post("/api/solve", json={"samples": samples, "arrays": False}).json()
    assert body["samples"] == samples


@pytest.mark.parametrize("preset, reason", [("table-1-literal", "no-flapping")])
def test_solve_rejected_preset(client, preset, reason):
    assert_reason(client.post("/api/solve", json={"preset": preset}), 422, reason)


def test_hinge_below_tilt_is_output_rotates(client):
    assert_reason(client.post("/api/solve", json={"hinge_angle_deg": 5}), 422,
                  "output-rotates", "hinge_angle_deg")


# ---------------------------------------------------------------- limits and errors


def test_body_over_64_kib_is_413_before_parsing(client):
    response = client.post("/api/solve", content=b"{" + b" " * 70_000 + b"}",
                           headers={"content-type": "application/json"})
    assert_reason(response, 413, "body-too-large")


def test_chunked_body_over_the_limit_is_413(client):
    def chunks():
        for _ in range(20):
            yield b" " * 4096

    response = client.put("/api/design", content=chunks(),
                          headers={"content-type": "application/json"})
    assert_reason(response, 413, "body-too-large")


def test_unknown_route_is_404_with_reason(client):
    assert_reason(client.get("/api/nothing"), 404, "not-found")


def test_wrong_method_is_405_with_reason(client):
    assert_reason(client.delete("/api/design"), 405, "method-not-allowed")


@pytest.mark.parametrize("path", ["/static/../app/server.py", "/static/%2e%2e/pyproject.toml",
                                  "/static/..%2f..%2fpyproject.toml", "/static/",
                                  "/static//etc/passwd"])
def test_static_files_never_leave_the_static_dir(client, path):
    assert client.get(path).status_code == 404


# ---------------------------------------------------------------- schema


def test_openapi_bounds_are_the_design_ranges(client):
    schemas = client.get("/openapi.json").json()["components"]["schemas"]
    props = schemas["DesignPatch"]["properties"]
    for name in parameter_names():
        rng = parameter_range(name)
        if rng is None:
            continue
        assert (props[name]["minimum"], props[name]["maximum"]) == (rng.min, rng.max), name
        assert props[name]["unit"] == rng.unit
    assert set(props) == {"preset", *parameter_names()}


def test_design_schema_route_has_every_field_and_default(client):
    body = client.get("/api/schema/design").json()
    assert {n: body["properties"][n]["default"] for n in parameter_names()} == \
        PROTOTYPE.as_dict()


# ---------------------------------------------------------------- pages and links


def test_viewer_page_is_viser_client_of_the_installed_package(client):
    import viser

    page = client.get("/", follow_redirects=True)       # a room of its own
    assert page.status_code == 200 and "<title>FlapLab</title>" in page.text
    assert viser.__version__ == "1.1.1"
    # viser's client is served as files (app.web.viser_client), its loader last, after
    # FlapLab's page scripts; its icon replaces viser's.
    tail = page.text[page.text.rindex("</head>"):]
    assert tail.rindex("/viser-client/1.1.1/boot.js") > tail.rindex("/static/viewer-title.js")
    assert len(client.get("/viser-client/1.1.1/client.js").content) > 1_000_000
    for script in ("/static/viewer-keys.js", "/static/viewer-title.js"):
        assert f'<script src="{script}"></script>' in tail
        assert client.get(script).status_code == 200
    assert '<link rel="icon" href="/favicon.ico"' in page.text and "data:image/svg" not in \
        page.text[:page.text.index("<title>")]


def test_favicon_is_the_lab_icon(client):
    icon = client.get("/favicon.ico")
    assert icon.status_code == 200 and icon.headers["content-type"].startswith("image/svg")
    assert icon.content.lstrip().startswith(b"<svg") or b"<svg" in icon.content[:200]
    assert client.get("/viewer", follow_redirects=False).headers["location"].endswith(
        "/viewer/")


def test_share_link_of_the_current_design(client, shared):
    shared.propose(crank_radius_mm=2.0)
    body = client.get("/api/share-link").json()
    assert body["query"] == "preset=paper-prototype&crank_radius_mm=2.0"
    assert body["path"] == "/share?" + body["query"]
    assert body["url"] == "http://127.0.0.1" + body["path"]


def test_share_link_of_a_design_that_moves_but_fails_opens_it_failing(client, shared):
    """The viewer shows such a design failing, so its link opens it (the API still rejects
    it by default: PUT /api/design answers 422 with the same reason)."""
    query = "preset=paper-prototype&hinge_angle_deg=5"
    assert client.get(f"/share?{query}").status_code == 200        # the page that opens it
    link = client.post(f"/share?{query}", follow_redirects=False)
    assert link.status_code == 303 and link.headers["location"].startswith("/r/")
    room_id = link.headers["location"].strip("/").split("/")[1]
    body = client.get(f"/api/rooms/{room_id}/design").json()
    assert body["design"]["hinge_angle_deg"] == 5.0
    assert [f["reason"] for f in body["failures"]][:1] == ["output-rotates"]
    assert shared.design.hinge_angle_deg == 90.0             # no other room changed
    assert_reason(client.put("/api/design", json={"hinge_angle_deg": 4.0}), 422,
                  "output-rotates", "hinge_angle_deg")


# ---------------------------------------------------------------- exports


def test_export_csv_is_app_report_csv(client, shared):
    shared.propose(crank_radius_mm=2.0)
    response = client.get("/api/export/cycle.csv?samples=24")
    assert response.headers["content-type"].startswith("text/csv")
    assert "attachment" in response.headers["content-disposition"]
    assert response.text == cycle_csv(solve(shared.design, 24))


def test_export_json_of_a_design_named_in_the_query(client, shared):
    response = client.get("/api/export/cycle.json?preset=paper-14-deg&samples=36")
    body = response.json()
    assert body["design"] == PRESETS["paper-14-deg"].as_dict() and body["samples"] == 36
    assert body["summary"]["flap_pp_deg"] == pytest.approx(14.0, abs=1e-3)
    assert shared.snapshot.generation == 0


def test_export_of_a_rejected_design_is_422(client):
    assert_reason(client.get("/api/export/mechanism.stl?preset=table-1-literal"), 422,
                  "no-flapping")
    assert_reason(client.get("/api/export/cycle.csv?samples=3"), 422, "invalid-parameter",
                  "samples")
    assert_reason(client.get("/api/export/mechanism.glb?crank_deg=-1"), 422,
                  "invalid-parameter", "crank_deg")


def parts_by_name() -> dict:
    return part_meshes(PROTOTYPE)


def test_export_stl_loads_back_with_named_watertight_parts(client):
    data = client.get("/api/export/mechanism.stl?crank_deg=90").content
    scene = trimesh.load(io.BytesIO(data), file_type="stl")
    parts = parts_by_name()
    assert set(scene.geometry) == set(parts)
    for name, mesh in scene.geometry.items():
        assert mesh.is_watertight == parts[name].mesh.is_watertight, name
        assert mesh.is_watertight, name   # every part of the mechanism is a solid
        assert mesh.volume == pytest.approx(parts[name].mesh.volume, rel=1e-6), name


def test_export_stl_is_posed_at_the_crank_angle(client):
    cycle = solve(PROTOTYPE, 3600)
    data = client.get("/api/export/mechanism.stl?crank_deg=90").content
    wing = trimesh.load(io.BytesIO(data), file_type="stl").geometry["wing"]
    at_rest = parts_by_name()["wing"].mesh.copy()
    at_rest.apply_transform(cycle.poses["frame"][900])
    assert wing.bounds == pytest.approx(at_rest.bounds, abs=1e-6)


def test_export_glb_loads_back_with_named_parts_in_metres(client):
    response = client.get("/api/export/mechanism.glb?crank_deg=45")
    assert response.headers["content-type"] == "model/gltf-binary"
    scene = trimesh.load(io.BytesIO(response.content), file_type="glb")
    parts = parts_by_name()
    assert set(scene.geometry) == set(parts)
    assert set(scene.graph.nodes_geometry) == set(parts)
    for name, mesh in scene.geometry.items():
        assert mesh.is_watertight, name
    posed_mm = mechanism_scene(PROTOTYPE, solve(PROTOTYPE, 3600), 450)
    assert scene.bounds == pytest.approx(posed_mm.bounds * 1e-3, abs=1e-9)


def test_export_html_embeds_a_viser_recording(client):
    response = client.get("/api/export/cycle.html?seconds=0.5")
    assert response.headers["content-type"].startswith("text/html")
    assert "window.__VISER_EMBED_DATA__=" in response.text
    assert_reason(client.get("/api/export/cycle.html?seconds=60"), 422, "invalid-parameter",
                  "seconds")
