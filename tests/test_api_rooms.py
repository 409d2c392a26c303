"""Rooms over the API: POST /api/rooms, GET /api/rooms/{id}, GET|PUT /api/rooms/{id}/design,
and /api/design as the default room. Room ids are never listed."""

from __future__ import annotations

import pytest
from web_helpers import assert_reason

from app.kinematics import PRESETS
from app.rooms import new_room_id
from app.web.review import editor_cookie

PROTOTYPE = PRESETS["paper-prototype"]
BASE = "http://127.0.0.1"


def test_open_a_room_on_a_preset_with_changes(lab_client, rooms):
    response = lab_client.post("/api/rooms", json={"preset": "figure-eight",
                                                "crank_radius_mm": 2.0})
    assert response.status_code == 201
    body = response.json()
    room = rooms.get(body["id"])
    assert room.design == PRESETS["figure-eight"].replace(crank_radius_mm=2.0)
    assert body["url"] == f"{BASE}/api/rooms/{room.id}"
    assert body["invite_url"] == f"{BASE}/r/{room.id}/"
    assert body["review"] is False and body["editor"] is True and body["browsers"] == 0
    assert body["design"] == room.design.as_dict() and "editor_token" not in body
    assert rooms.default.design == PROTOTYPE


def test_an_empty_body_opens_a_room_on_the_paper_prototype(lab_client, rooms):
    body = lab_client.post("/api/rooms", json={}).json()
    assert rooms.get(body["id"]).design == PROTOTYPE


def test_a_room_describes_itself_and_counts_browsers(lab_client, rooms):
    room_id = lab_client.post("/api/rooms", json={}).json()["id"]
    rooms.join(room_id)
    body = lab_client.get(f"/api/rooms/{room_id}").json()
    assert body["browsers"] == 1 and body["id"] == room_id and body["generation"] == 0


def test_a_rooms_design_is_read_and_changed_there_only(lab_client, rooms):
    a = lab_client.post("/api/rooms", json={}).json()["id"]
    b = lab_client.post("/api/rooms", json={}).json()["id"]
    changed = lab_client.put(f"/api/rooms/{a}/design", json={"crank_radius_mm": 2.0})
    assert changed.status_code == 200 and changed.json()["generation"] == 1
    assert lab_client.get(f"/api/rooms/{a}/design").json()["design"]["crank_radius_mm"] == 2.0
    assert rooms.get(b).design == PROTOTYPE and rooms.default.design == PROTOTYPE
    assert_reason(lab_client.put(f"/api/rooms/{a}/design", json={"hinge_angle_deg": 5.0}), 422,
                  "output-rotates")
    assert rooms.get(a).snapshot.generation == 1


def test_api_design_is_the_default_room_and_says_where_to_watch_it(lab_client, rooms):
    body = lab_client.get("/api/design").json()
    assert body["room"] == rooms.default.id
    assert body["invite_url"] == f"{BASE}/r/{rooms.default.id}/"
    lab_client.put("/api/design", json={"crank_radius_mm": 2.0})
    assert lab_client.get(f"/api/rooms/{rooms.default.id}/design").json()["design"][
        "crank_radius_mm"] == 2.0


def test_a_review_room_returns_its_editor_token_once(lab_client, rooms):
    made = lab_client.post("/api/rooms", json={"review": True}).json()
    room_id, token = made["id"], made["editor_token"]
    assert made["review"] is True and len(token) >= 32
    assert made["editor_url"] == f"{BASE}/r/{room_id}/?editor={token}"
    described = lab_client.get(f"/api/rooms/{room_id}").json()
    assert "editor_token" not in described and "editor_url" not in described
    assert described["editor"] is False and described["review"] is True
    assert_reason(lab_client.put(f"/api/rooms/{room_id}/design", json={"crank_radius_mm": 2.0}),
                  403, "read-only")
    ok = lab_client.put(f"/api/rooms/{room_id}/design", json={"crank_radius_mm": 2.0},
                    headers={"Authorization": f"Bearer {token}"})
    assert ok.status_code == 200 and rooms.get(room_id).design.crank_radius_mm == 2.0
    login = lab_client.get(made["editor_url"].removeprefix(BASE), follow_redirects=False)
    assert login.status_code == 303 and editor_cookie(room_id) in login.headers["set-cookie"]
    # The cookie belongs to the room's page and socket (/r/<id>): the API never receives it.
    assert lab_client.get(f"/api/rooms/{room_id}").json()["editor"] is False
    assert lab_client.get(f"/api/rooms/{room_id}", headers={
        "Authorization": f"Bearer {token}"}).json()["editor"] is True


def test_an_unknown_room_is_404(lab_client):
    for response in (lab_client.get(f"/api/rooms/{new_room_id()}"),
                     lab_client.get(f"/api/rooms/{new_room_id()}/design"),
                     lab_client.put(f"/api/rooms/{new_room_id()}/design", json={})):
        assert_reason(response, 404, "not-found", "room_id")


def test_a_full_lab_is_503_lab_full(lab_client, rooms):
    for _ in range(3):
        rooms.join(new_room_id())
    response = lab_client.post("/api/rooms", json={})
    assert_reason(response, 503, "lab-full")
    assert response.headers["retry-after"] and len(rooms) == 4


@pytest.mark.parametrize("body, reason, parameter", [
    ({"review": "yes"}, "invalid-parameter", "review"),
    ({"crank_radius_mm": 99}, "invalid-parameter", "crank_radius_mm"),
    ({"preset": "paper-prototype", "hinge_angle_deg": 5}, "output-rotates", "hinge_angle_deg"),
    ({"room": "mine"}, "invalid-parameter", "room"),
])
def test_a_bad_room_request_opens_nothing(lab_client, rooms, body, reason, parameter):
    before = len(rooms)
    assert_reason(lab_client.post("/api/rooms", json=body), 422, reason, parameter)
    assert len(rooms) == before


def test_room_ids_are_never_listed(lab_client):
    lab_client.post("/api/rooms", json={})
    assert_reason(lab_client.get("/api/rooms"), 405, "method-not-allowed")
    paths = lab_client.get("/openapi.json").json()["paths"]
    assert set(paths["/api/rooms"]) == {"post"}
    assert "get" not in paths.get("/api/rooms", {})
