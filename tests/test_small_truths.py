"""Small untruths a newcomer met (issue 21 point 4), each checked: a browser gets a page, not
JSON, where nothing is served; HEAD answers like GET; /redoc asks no other host for anything;
the command line names itself as it was started; the start-up line tells the truth about
rooms; messages name parameters in words and never print "-0.000"."""

from __future__ import annotations

import re
import subprocess
import sys

import pytest
from fastapi.testclient import TestClient

from app.cli import main, program_name
from app.kinematics import PRESETS, solve
from app.rooms import RoomRegistry
from app.server import running_line
from app.viewer.lessons import lesson
from app.web import create_app
from app.web.html import REASON_HEADER

BROWSER = {"Accept": "text/html,application/xhtml+xml,application/xml;q=0.9,*/*;q=0.8"}


@pytest.fixture(scope="module")
def client():
    rooms = RoomRegistry(PRESETS["paper-prototype"], max_rooms=4)
    with TestClient(create_app(rooms), base_url="http://127.0.0.1") as c:
        c.rooms = rooms
        yield c


@pytest.mark.parametrize("path", ["/r/", "/r", "/nothing-here", "/r/abc/def", "/api/nope"])
def test_a_browser_gets_a_page_where_nothing_is_served(client, path):
    page = client.get(path, headers=BROWSER, follow_redirects=False)
    assert page.status_code == 404 and page.headers["content-type"].startswith("text/html")
    assert page.headers[REASON_HEADER] == "not-found"
    assert f"Nothing is served at {path}." in page.text and 'href="/"' in page.text
    if path == "/r" or path.startswith("/r/"):
        assert "/r/ followed by its id" in page.text


@pytest.mark.parametrize("accept", [None, "*/*", "application/json",
                                    "application/json, text/html;q=0.5"])
def test_a_json_client_still_gets_json(client, accept):
    headers = {"Accept": accept} if accept else {}
    answer = client.get("/r/", headers=headers)
    assert answer.status_code == 404 and answer.json()["reason"] == "not-found"


def test_a_browser_opening_a_post_only_route_gets_a_page_naming_the_method(client):
    page = client.get("/api/solve", headers=BROWSER)
    assert page.status_code == 405 and page.headers["content-type"].startswith("text/html")
    assert "it takes POST, OPTIONS" in page.text and page.headers["allow"] == "POST, OPTIONS"
    assert client.get("/api/solve").json()["reason"] == "method-not-allowed"


@pytest.mark.parametrize("path", ["/", "/about", "/docs", "/redoc", "/api/health",
                                  "/api/presets", "/favicon.ico", "/static/style.css",
                                  "/share?preset=figure-eight", "/nothing-here"])
def test_head_answers_like_get_without_a_body(client, path):
    get = client.get(path, follow_redirects=False)
    head = client.head(path, follow_redirects=False)
    assert head.status_code == get.status_code and head.content == b""
    assert head.headers.get("content-length") == get.headers.get("content-length")
    assert head.headers.get("content-type") == get.headers.get("content-type")


def test_head_of_a_room_page_is_the_page_without_it(client):
    path = f"/r/{client.rooms.default.id}/"
    head = client.head(path)
    assert head.status_code == 200 and head.content == b""
    assert int(head.headers["content-length"]) == len(client.get(path).content)


def test_head_is_in_the_allow_header_wherever_get_is(client):
    assert client.options("/api/design").headers["allow"] == "GET, HEAD, PUT, OPTIONS"


def test_redoc_asks_no_other_host_for_its_logo(client):
    page = client.get("/redoc").text
    script = re.search(r'<script src="([^"]+redoc[^"]+)"', page).group(1)
    body = client.get(script)
    assert body.status_code == 200 and body.headers["content-type"].startswith("text/javascript")
    assert b"cdn.redoc.ly" not in body.content and b"API docs by Redocly" in body.content
    assert len(body.content) > 500_000                    # ReDoc itself, not a stub


@pytest.mark.parametrize("argv, usage", [(["flaplab"], "usage: flaplab"),
                                         (["-m", "app"], "usage: python -m app")])
def test_help_names_the_program_as_it_was_started(argv, usage):
    if argv[0] == "flaplab":
        script = ("import sys; sys.argv[0] = '/usr/local/bin/flaplab'; from app.cli import "
                  "main; main(['--help'])")
        command = [sys.executable, "-c", script]
    else:
        command = [sys.executable, *argv, "--help"]
    out = subprocess.run(command, capture_output=True, text=True, timeout=60).stdout
    assert out.startswith(usage + " "), out[:80]


def test_program_name_reads_argv0():
    assert program_name("/home/me/.venv/bin/flaplab") == "flaplab"
    assert program_name("/work/app/__main__.py") == "python -m app"


def test_main_usage_uses_the_given_name(capsys):
    with pytest.raises(SystemExit):
        main(["--help"], prog="flaplab")
    assert capsys.readouterr().out.startswith("usage: flaplab ")


def test_the_start_up_line_tells_the_truth_about_rooms():
    url = "http://127.0.0.1:8000/"
    assert "a room of its own for each browser" in running_line(url)
    review = running_line(url, review=True)
    assert "own" not in review and "presenter's room" in review


@pytest.mark.parametrize("name", list(PRESETS))
def test_no_lesson_prints_a_negative_zero(name):
    text = lesson(solve(PRESETS[name], require=False))
    assert not re.search(r"-0\.0+(?!\d*[1-9])\b", text), text
