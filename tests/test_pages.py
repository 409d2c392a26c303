"""The pages: `/` leads to a fresh room without making one, a room's page, the share link's
page and its POST (a copy in a new room), the old /viewer/ links, the about page. No GET
changes anything."""

from __future__ import annotations

import re

import pytest
import viser
from web_helpers import assert_page, assert_reason

from app.kinematics import PRESETS
from app.rooms import new_room_id
from app.web import share_query

PROTOTYPE = PRESETS["paper-prototype"]
BASE = "http://127.0.0.1"


def room_of(rooms, response):
    """The room a 303 leads to."""
    match = re.fullmatch(r"/r/([\w-]+)/", response.headers["location"])
    assert response.status_code == 303 and match, response.headers
    return rooms.get(match.group(1))


def test_the_entrance_leads_each_visit_to_a_fresh_room_and_makes_none(lab_client, rooms):
    before = len(rooms)
    first = lab_client.get("/", follow_redirects=False)
    second = lab_client.get("/", follow_redirects=False)
    paths = {first.headers["location"], second.headers["location"]}
    assert first.status_code == second.status_code == 303 and len(paths) == 2
    assert all(re.fullmatch(r"/r/[\w-]{24}/", p) for p in paths)
    assert first.headers["cache-control"] == "no-store" and len(rooms) == before


def test_a_room_page_is_viser_client_and_makes_nothing(lab_client, rooms):
    before = len(rooms)
    page = lab_client.get(f"/r/{new_room_id()}/")
    assert page.status_code == 200 and "<title>FlapLab</title>" in page.text
    assert f"/viser-client/{viser.__version__}/boot.js" in page.text
    assert page.headers["cache-control"] == "no-cache" and len(rooms) == before


@pytest.mark.parametrize("query", ["websocket=ws://x/r/y", "playbackPath=http://x/a.viser",
                                   "websocket=ws://x/&websocket=ws://y/"])
def test_a_room_link_to_another_server_goes_to_the_room_itself(lab_client, rooms, query):
    room_id = new_room_id()
    page = lab_client.get(f"/r/{room_id}/?{query}&darkMode=1", follow_redirects=False)
    assert page.status_code == 303 and page.headers["location"] == f"/r/{room_id}/?darkMode=1"
    assert lab_client.get(f"/r/{room_id}/?{query}").status_code == 200
    assert rooms.default.snapshot.generation == 0


@pytest.mark.parametrize("room_id", ["short", "bad.id.here", "x" * 41])
def test_a_page_for_an_impossible_room_id_says_so(lab_client, room_id):
    assert_page(lab_client.get(f"/r/{room_id}/"), 404, "not-found", "not the address",
                'href="/"')


def test_a_full_lab_says_so_on_the_page(lab_client, rooms):
    held = [rooms.join(new_room_id())[0] for _ in range(3)]   # + the default room = 4
    assert_page(lab_client.get(f"/r/{new_room_id()}/"), 503, "lab-full", "4 rooms", "limit")
    assert lab_client.get(f"/r/{held[0].id}/").status_code == 200   # an open room still opens


def test_old_viewer_links_still_open(lab_client, rooms):
    response = lab_client.get("/viewer/", follow_redirects=False)
    assert response.status_code == 303 and response.headers["location"].startswith("/r/")
    response = lab_client.get("/viewer", follow_redirects=False)
    assert response.headers["location"].endswith("/viewer/")
    response = lab_client.get("/viewer/?preset=paper-prototype&crank_radius_mm=2",
                          follow_redirects=False)
    assert response.status_code == 303
    assert response.headers["location"] == "/share?preset=paper-prototype&crank_radius_mm=2"


def test_a_room_page_with_a_design_query_goes_through_share(lab_client):
    response = lab_client.get(f"/r/{new_room_id()}/?preset=figure-eight", follow_redirects=False)
    assert response.headers["location"] == "/share?preset=figure-eight"


def test_a_share_link_is_a_page_that_posts_it_and_changes_nothing(lab_client, rooms):
    design = PRESETS["figure-eight"].replace(wing_span_mm=50.0, branch=-1)
    before = len(rooms)
    page = lab_client.get("/share?" + share_query(design) + "&websocket=ws://x")
    assert page.status_code == 200 and page.headers["content-type"].startswith("text/html")
    action = f'action="/share?{share_query(design)}"'.replace("&", "&amp;")
    assert 'method="post"' in page.text and action in page.text
    assert "<script>" in page.text and "<button" in page.text      # with and without JS
    assert len(rooms) == before and rooms.default.snapshot.generation == 0


def test_posting_a_share_link_opens_a_copy_in_a_new_room(lab_client, rooms):
    design = PRESETS["figure-eight"].replace(wing_span_mm=50.0, branch=-1)
    first = room_of(rooms, lab_client.post("/share?" + share_query(design),
                                       follow_redirects=False))
    second = room_of(rooms, lab_client.post("/share?" + share_query(design),
                                        follow_redirects=False))
    assert first is not second and first.design == second.design == design
    assert rooms.default.design == PROTOTYPE
    first.propose(crank_radius_mm=2.0)
    assert second.design == design


def test_posting_a_share_link_to_a_full_lab_says_so(lab_client, rooms):
    for _ in range(3):
        rooms.join(new_room_id())
    assert_page(lab_client.post("/share?preset=figure-eight"), 503, "lab-full", "limit")


@pytest.mark.parametrize("query, reason, words", [
    ("preset=unknown", "invalid-parameter", "preset"),
    ("crank_radius_mm=big", "invalid-parameter", "crank radius"),
    ("crank_radius_mm=1&crank_radius_mm=2", "invalid-parameter", "twice"),
    ("colour=red", "invalid-parameter", "colour"),
])
def test_a_bad_share_link_is_a_page_that_says_why_and_changes_nothing(lab_client, rooms, query,
                                                                       reason, words):
    before = len(rooms)
    for response in (lab_client.get("/share?" + query), lab_client.post("/share?" + query)):
        assert_page(response, 422, reason, "cannot open", words)
        assert "{" not in response.text.split("<main>")[1]          # words, not JSON
    assert len(rooms) == before and rooms.default.snapshot.generation == 0


def test_the_about_page_has_the_landing_text_and_links(lab_client):
    page = lab_client.get("/about")
    assert page.status_code == 200 and "text/html" in page.headers["content-type"]
    assert 'href="/"' in page.text and 'href="/docs"' in page.text
    for text in ("--review", "/api/sweep", "/api/sweeps", "/api/synthesize", "/api/jacobian",
                 "/api/session", "/api/rooms", "Bearer", "Invite to this room",
                 "Share this design", "view only"):
        assert text in page.text, text
    assert lab_client.get("/static/style.css").status_code == 200
    routes = set(lab_client.get("/openapi.json").json()["paths"])
    assert {"/api/sweep", "/api/sweeps", "/api/sweeps/{job_id}", "/api/synthesize",
            "/api/jacobian", "/api/session", "/api/rooms", "/api/rooms/{room_id}",
            "/api/rooms/{room_id}/design"} <= routes


def test_docs_page_has_swagger(lab_client):
    assert "swagger" in lab_client.get("/docs").text.lower()


def test_unknown_api_route_is_still_json(lab_client):
    assert_reason(lab_client.get("/api/nothing"), 404, "not-found")


@pytest.mark.parametrize("room_id", ["ZZZZZZZZZZZZZZZZ", "aaaaaaaa"])
def test_a_mistyped_or_chosen_room_id_is_404_and_opens_nothing(lab_client, rooms, room_id):
    before = len(rooms)
    page = lab_client.get(f"/r/{room_id}/")
    assert page.status_code == 404 and "not the address of a room" in page.text
    assert 'href="/"' in page.text and len(rooms) == before
    typo = new_room_id()
    assert lab_client.get(f"/r/{typo[:-1]}{'A' if typo[-1] != 'A' else 'B'}/").status_code \
        == 404
