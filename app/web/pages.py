"""The pages: the landing page, `/share?...` links, and the viewer's page under /viewer/.

A share link is `/share?preset=<name>&<param>=<value>...`. Opening it makes that design the
shared one (through `SharedDesign.propose`, so every open browser follows, as in a design
review) and redirects (303) to the plain `/viewer/`: reloading the viewer later does not
re-apply an old link over newer changes. `/viewer/?preset=...` is accepted too and redirected
through `/share`.

Review mode: the editor link `/viewer/?editor=<token>` sets the HttpOnly, SameSite=Strict
editor cookie and redirects (303) to the plain `/viewer/`, so the token does not stay in the
address bar or the history; a wrong token is 403 `invalid-token`. Opening a share link
applies a design, so in review mode it is the editor's only (403 `read-only` for others).
"""

from __future__ import annotations

import functools
import re
from pathlib import Path
from typing import Annotated

import viser
from fastapi import APIRouter, Depends, HTTPException, Request
from fastapi.openapi.docs import get_swagger_ui_html
from fastapi.responses import FileResponse, HTMLResponse, RedirectResponse, Response

from ..kinematics import DesignError
from ..state import SharedDesign
from .api.deps import get_shared
from .errors import design_rejected, error_body
from .review import EDITOR_COOKIE, EDITOR_QUERY, ReviewGate, get_review, require_editor
from .share import SHARE_PATH, design_from_query, has_design_parameters

VIEWER_PATH = "/viewer/"


#: What FlapLab adds to viser's page: its icon, and its assets under static/ (arrow keys on
#: a slider move the slider only; the tab title names the design; number boxes fit values).
PAGE_ICON = '<link rel="icon" href="/favicon.ico" type="image/svg+xml" />'
PAGE_ASSETS = ('<link rel="stylesheet" href="/static/viewer.css">\n'
               '<script src="/static/viewer-keys.js"></script>\n'
               '<script src="/static/viewer-title.js"></script>\n')


@functools.cache
def viewer_page() -> bytes:
    """viser's client page, from the installed package (the same version as the server),
    with FlapLab's icon, title and page assets."""
    page = (Path(viser.__file__).parent / "client" / "build" / "index.html").read_text()
    page = re.sub(r'<link\s+rel="icon"\s+href="[^"]*"\s*/>', PAGE_ICON, page, count=1)
    page = page.replace("<title>Viser</title>", "<title>FlapLab</title>", 1)
    head, body_end, tail = page.rpartition("</body>")
    return (head + PAGE_ASSETS + body_end + tail).encode()


def favicon(request: Request) -> FileResponse:
    """The lab's icon (static/favicon.svg), where browsers look for it."""
    return FileResponse(request.app.state.static_dir / "favicon.svg", media_type="image/svg+xml")


def landing(request: Request) -> FileResponse:
    """What FlapLab is, the viewer, the API (static/index.html)."""
    return FileResponse(request.app.state.static_dir / "index.html", media_type="text/html")


def viewer(request: Request) -> Response:
    """The viewer page; it opens its websocket at /viewer, which is proxied to viser."""
    if EDITOR_QUERY in request.query_params:
        return editor_login(get_review(request), request.query_params[EDITOR_QUERY])
    if has_design_parameters(request.query_params):
        return RedirectResponse(f"{SHARE_PATH}?{request.url.query}", status_code=303)
    return HTMLResponse(viewer_page(), headers={"Cache-Control": "no-cache"})


def editor_login(review: ReviewGate, token: str) -> Response:
    """Trade the editor link's token for the editor cookie, then show the plain viewer."""
    if not review.enabled:
        return RedirectResponse(VIEWER_PATH, status_code=303)   # everyone edits anyway
    if not review.matches(token):
        raise HTTPException(403, detail=error_body(
            "invalid-token", "This editor link is not valid for this server (a new link is "
            "printed each time FlapLab starts in review mode).", EDITOR_QUERY))
    response = RedirectResponse(VIEWER_PATH, status_code=303)
    response.set_cookie(EDITOR_COOKIE, token, httponly=True, samesite="strict", path="/")
    return response


def share(request: Request, shared: Annotated[SharedDesign, Depends(get_shared)]) -> Response:
    """Open a shared design: apply the link's design to the shared one, then show the viewer.

    Only the link's own names count (`websocket`, which viser's page adds to its URL, is
    ignored). An invalid link is a 422 with its reason, and changes nothing.
    """
    try:
        design = design_from_query(request.query_params.multi_items(), ignore=("websocket",))
        shared.propose(design, source="share", require=False)   # shown failing if it fails
    except DesignError as err:
        raise design_rejected(err) from None
    return RedirectResponse(VIEWER_PATH, status_code=303)


def docs(request: Request) -> HTMLResponse:
    """Swagger UI for the OpenAPI schema; offline, a plain list of the routes instead."""
    page = get_swagger_ui_html(openapi_url=request.app.openapi_url,
                               title=f"{request.app.title} API")
    html = page.body.decode().replace(
        "</body>", '<script src="/static/docs-fallback.js"></script>\n</body>')
    return HTMLResponse(html)


def build_router() -> APIRouter:
    router = APIRouter(tags=["pages"], include_in_schema=False)
    router.add_api_route("/", landing, methods=["GET"])
    router.add_api_route("/docs", docs, methods=["GET"])
    router.add_api_route("/favicon.ico", favicon, methods=["GET"])
    router.add_api_route(VIEWER_PATH, viewer, methods=["GET"])
    router.add_api_route(SHARE_PATH, share, methods=["GET"],
                         dependencies=[Depends(require_editor)])
    return router
