"""The pages: the lab's rooms, share links, the about page and the API docs.

No GET here changes anything (a room comes into being only when its first viewer socket
connects, see `app.web.proxy`; a share link opens through a POST):

- `/` redirects (303) to `/r/<fresh random id>/`: each browser that opens the lab gets a
  room of its own. In review mode (`--review`) it redirects to the presenter's room.
- `/r/<id>/` is the lab in room <id>: viser's page, whose websocket `/r/<id>` joins that
  room. Its address is the "invite to this room" link. If the lab or the room is full, a
  page says so (503) instead.
- `/share?preset=<name>&<param>=<value>...` is a "share this design" link: a page that
  POSTs the same link (at once with a script, or with its button), and `POST /share` opens a
  new room with a copy of that design and redirects (303) to it. A share link never changes
  an existing room. An invalid link is a page that says why (422).
- `/viewer/` (old links) redirects like `/`; `/viewer/?preset=...` goes through `/share`.

Review rooms: the editor link `/r/<id>/?editor=<token>` sets the room's HttpOnly,
SameSite=Strict editor cookie and redirects (303) to the plain `/r/<id>/`, so the token does
not stay in the address bar or the history; a wrong token is a 403 page `invalid-token`.
In review mode a share link is the presenter's only; anyone else gets a page that explains.
"""

from __future__ import annotations

import asyncio
import functools
import re
from urllib.parse import urlencode

from fastapi import APIRouter, Request
from fastapi.responses import FileResponse, HTMLResponse, RedirectResponse, Response

from .. import compat
from ..kinematics import Design, DesignError
from ..rooms import (
    RoomRegistry,
    RoomsBusy,
    RoomsFull,
    made_here,
    valid_room_id,
)
from .headers import viewer_policy
from .html import notice_page, post_page
from .review import EDITOR_QUERY, editor_cookie, is_editor
from .share import SHARE_PATH, design_from_query, has_design_parameters, share_query
from .sockets import SocketBook
from .viser_client import FOREIGN_SOURCE_QUERIES, client_files

VIEWER_PATH = "/viewer/"
ROOM_PREFIX = "/r/"
ABOUT_PATH = "/about"


def room_path(room_id: str) -> str:
    """The address of a room (its "invite to this room" link, without the host)."""
    return f"{ROOM_PREFIX}{room_id}/"


#: What FlapLab adds to viser's page: its icon, and its assets under static/ (arrow keys on
#: a slider move the slider only; the tab title names the design; number boxes fit values;
#: what is typed into a number box reaches the lab as typed).
PAGE_ICON = '<link rel="icon" href="/favicon.ico" type="image/svg+xml" />'
PAGE_ASSETS = ('<link rel="stylesheet" href="/static/viewer.css">\n'
               '<script src="/static/viewer-keys.js"></script>\n'
               '<script src="/static/viewer-title.js"></script>\n'
               '<script src="/static/viewer-tabs.js"></script>\n'
               '<script src="/static/viewer-numbers.js"></script>\n')


@functools.cache
def viewer_page() -> bytes:
    """viser's client page (the installed package's, the same version as the server), its
    script served as files the page's Content-Security-Policy allows
    (`app.web.viser_client`), with FlapLab's icon, title and page assets."""
    files = client_files()
    head = re.sub(compat.CLIENT_PAGE_ICON_PATTERN, PAGE_ICON, files.head, count=1)
    head = head.replace(compat.CLIENT_PAGE_TITLE, "<title>FlapLab</title>", 1)
    return (f'<!doctype html>\n<html lang="en">\n  <head>{head}'
            f'<link rel="stylesheet" href="{files.path("client.css")}">\n  </head>\n'
            '  <body>\n    <noscript>You need to enable JavaScript to run this app.</noscript>\n'
            '    <div id="root"></div>\n' + PAGE_ASSETS
            + f'<script src="{files.path("boot.js")}"></script>\n  </body>\n</html>\n').encode()


def favicon(request: Request) -> FileResponse:
    """The lab's icon (static/favicon.svg), where browsers look for it."""
    return FileResponse(request.app.state.static_dir / "favicon.svg", media_type="image/svg+xml")


def rooms_of(request: Request) -> RoomRegistry:
    return request.app.state.rooms


def entrance(request: Request) -> Response:
    """`/`: a new room of your own (nothing is made until its page connects), or in review
    mode the presenter's room."""
    return RedirectResponse(_entrance_path(request), status_code=303,
                            headers={"Cache-Control": "no-store"})


def _entrance_path(request: Request) -> str:
    if request.app.state.review_mode:
        return room_path(rooms_of(request).default.id)
    return room_path(rooms_of(request).new_id())   # with the worker's prefix (workers mode)


def about(request: Request) -> FileResponse:
    """What FlapLab is, its links, review mode and the API (static/about.html)."""
    return FileResponse(request.app.state.static_dir / "about.html", media_type="text/html")


def old_viewer(request: Request) -> Response:
    """`/viewer/` from before rooms: the editor link of the default room, a share link, or
    the entrance."""
    query = request.query_params
    if EDITOR_QUERY in query:
        return editor_login(request, rooms_of(request).default.id, query[EDITOR_QUERY])
    if has_design_parameters(query):
        return RedirectResponse(f"{SHARE_PATH}?{request.url.query}", status_code=303)
    return entrance(request)


def room(request: Request, room_id: str) -> Response:
    """The lab in room `room_id` (viser's page; its websocket joins the room)."""
    query = request.query_params
    if any(name in query for name in FOREIGN_SOURCE_QUERIES) and valid_room_id(room_id):
        return _without_foreign_source(request, room_id)
    if EDITOR_QUERY in query:
        return editor_login(request, room_id, query[EDITOR_QUERY])
    rooms = rooms_of(request)
    if request.app.state.review_mode and room_id not in rooms:
        return RedirectResponse(room_path(rooms.default.id), status_code=303)
    if not valid_room_id(room_id) or (room_id not in rooms and not made_here(room_id)):
        # 404, not a fresh room under another id: a mistyped or made-up address says so
        # instead of silently opening an empty room; a room's id is made by the lab only.
        return notice_page("No such room", [
            "This is not the address of a room of this lab: a room's address is /r/ followed by "
            "the id the lab made for it, as in the link you were given. It may be mistyped, "
            "or from before the lab restarted."], 404,
            links=[("Open a new room", "/")], reason="not-found")
    if has_design_parameters(query):
        return RedirectResponse(f"{SHARE_PATH}?{request.url.query}", status_code=303)
    full = _full_reason(request, room_id)
    if full:
        return notice_page("The lab is full", [full], 503, links=[("Try again", room_path(
            room_id))], reason="lab-full", headers={"Retry-After": "30"})
    return HTMLResponse(viewer_page(), headers={"Cache-Control": "no-cache",
                                                "Content-Security-Policy": viewer_policy()})


def _without_foreign_source(request: Request, room_id: str) -> Response:
    """A link that would point the room's page at another server (`?websocket=...`) or
    recording: 303 to the same room without those parameters (its page only ever connects
    to its own room)."""
    kept = urlencode([(k, v) for k, v in request.query_params.multi_items()
                      if k not in FOREIGN_SOURCE_QUERIES])
    return RedirectResponse(room_path(room_id) + (f"?{kept}" if kept else ""), status_code=303,
                            headers={"Cache-Control": "no-store"})


def _full_reason(request: Request, room_id: str) -> str | None:
    """Why a browser could not be in room `room_id` now (None: it could)."""
    book: SocketBook = request.app.state.sockets
    reason = book.refusal(room_id)
    if reason is None and not rooms_of(request).has_room_for(room_id):
        reason = str(RoomsFull(rooms_of(request).max_rooms))
    return reason


def editor_login(request: Request, room_id: str, token: str) -> Response:
    """Trade an editor link's token for the room's editor cookie, then show the room."""
    target = rooms_of(request).get(room_id) if valid_room_id(room_id) else None
    if target is None or not target.review:
        return RedirectResponse(room_path(room_id) if valid_room_id(room_id) else "/",
                                status_code=303)   # everyone edits there anyway
    if not target.is_editor((token,)):
        return notice_page("This editor link is not valid", [
            "It does not carry this room's editor token. A new editor link is printed each "
            "time FlapLab starts in review mode."], 403,
            links=[("Follow the presenter", room_path(room_id))], reason="invalid-token")
    response = RedirectResponse(room_path(room_id), status_code=303)
    # Scoped to the room's page and socket (/r/<id>, /r/<id>/): no other path of the lab, and
    # so no script on another page, sends it.
    response.set_cookie(editor_cookie(room_id), token, httponly=True, samesite="strict",
                        path=ROOM_PREFIX + room_id)
    return response


def share_page(request: Request) -> Response:
    """A share link: a page that opens the linked design in a new room with a POST."""
    design = _shared_design(request)
    if not isinstance(design, Design):
        return design
    return post_page("A shared design", [
        "This link opens a copy of a design in a new room of your own. No other room "
        "changes: whoever sent it keeps theirs."],
        action=f"{SHARE_PATH}?{share_query(design)}", button="Open my copy")


async def share_open(request: Request) -> Response:
    """POST /share: a new room with the link's design, then its page (303). The room is
    built off the request workers (building one is slow next to a request: see
    docs/benchmarks.md, bench_rooms.py)."""
    design = _shared_design(request)
    if not isinstance(design, Design):
        return design
    try:
        opened = await asyncio.to_thread(rooms_of(request).create, design)
    except RoomsFull as err:
        return notice_page("The lab is full", [str(err)], 503, reason="lab-full",
                           headers={"Retry-After": "30"})
    except RoomsBusy as err:
        return notice_page("The lab is busy", [str(err)], 429, reason="busy",
                           links=[("Try again", f"{SHARE_PATH}?{share_query(design)}")],
                           headers={"Retry-After": "5"})
    return RedirectResponse(room_path(opened.id), status_code=303)


def _shared_design(request: Request) -> Design | Response:
    """The design a share link names, or the page that says why it cannot open here.

    Only the link's own names count (`websocket`, which viser's page adds to its URL, is
    ignored)."""
    rooms = rooms_of(request)
    if request.app.state.review_mode and not is_editor(rooms.default, request.cookies,
                                                       request.headers):
        return notice_page("View only: a review is running", [
            "This FlapLab runs a review: everyone follows the presenter's design, so a "
            "shared design cannot open here. Ask the presenter to open it, or follow the "
            "presenter."], 403,
            links=[("Follow the presenter", room_path(rooms.default.id))], reason="read-only")
    try:
        design = design_from_query(request.query_params.multi_items(), ignore=("websocket",))
        rooms.check(design, require=False)      # a copy that moves is shown, failing
        return design
    except DesignError as err:
        return notice_page("This share link cannot open", [
            f"It names a design FlapLab cannot show: {err.message}",
            "Check the link, or start from the lab and set the design there."], 422,
            links=[("Open the lab", "/")], reason=err.reason)


def build_router() -> APIRouter:
    router = APIRouter(tags=["pages"], include_in_schema=False)
    router.add_api_route("/", entrance, methods=["GET"])
    router.add_api_route(ABOUT_PATH, about, methods=["GET"])
    router.add_api_route("/favicon.ico", favicon, methods=["GET"])
    router.add_api_route(VIEWER_PATH, old_viewer, methods=["GET"])
    router.add_api_route(ROOM_PREFIX + "{room_id}/", room, methods=["GET"])
    router.add_api_route(SHARE_PATH, share_page, methods=["GET"])
    router.add_api_route(SHARE_PATH, share_open, methods=["POST"])
    return router
