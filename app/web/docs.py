"""The API documentation pages, served from this machine: /docs (Swagger UI) and /redoc (ReDoc).

FastAPI's own pages load Swagger UI and ReDoc from a CDN, so without a network they stay blank.
These follow FastAPI's documented self-hosting: the pages come from FastAPI's
`get_swagger_ui_html` and `get_redoc_html`, their JavaScript and CSS from the `fastapi-offline`
package (a maintained bundle of both, served under `ASSETS_URL`). A Content-Security-Policy
keeps both pages to this server, and ReDoc's script is served with the address of the one
remote picture it shows (Redocly's logo) replaced. Both render the OpenAPI descriptions (the
app's, each route's docstring) as markdown.
"""

from __future__ import annotations

import functools
import importlib.resources
from pathlib import Path

from fastapi import APIRouter, FastAPI, Request
from fastapi.openapi.docs import get_redoc_html, get_swagger_ui_html
from fastapi.responses import HTMLResponse, Response
from fastapi.staticfiles import StaticFiles

DOCS_URL, REDOC_URL = "/docs", "/redoc"
#: Where Swagger UI's and ReDoc's JavaScript and CSS are served, and the package they come from.
ASSETS_URL, ASSETS_PACKAGE = "/docs-assets", "fastapi_offline"
FAVICON_URL = "/static/favicon.svg"

#: Swagger UI options. No online validator: by default Swagger UI sends the schema's URL to
#: validator.swagger.io to draw a badge.
SWAGGER_UI_PARAMETERS = {"validatorUrl": None}

#: This server only: its own files, the inline script and style the pages carry, data: and
#: blob: URLs (ReDoc's search worker); no other host, for any kind of request.
CONTENT_SECURITY_POLICY = "default-src 'self' 'unsafe-inline' data: blob:"


#: ReDoc's script, served from this machine with its one remote asset replaced: the sidebar's
#: "API docs by Redocly" link shows a logo from Redocly's CDN, which the policy above refuses
#: (an error in the browser's console on every visit); an empty picture takes its place.
REDOC_JS = "redoc.standalone.js"
REDOC_LOGO = "https://cdn.redoc.ly/redoc/logo-mini.svg"
EMPTY_PICTURE = "data:image/svg+xml,%3Csvg xmlns='http://www.w3.org/2000/svg'/%3E"


def install_docs(app: FastAPI) -> None:
    """Serve /docs, /redoc and their assets on `app` (made with docs_url=redoc_url=None)."""
    router = APIRouter(tags=["docs"], include_in_schema=False)
    router.add_api_route(DOCS_URL, swagger_ui, methods=["GET"])
    router.add_api_route(REDOC_URL, redoc, methods=["GET"])
    router.add_api_route(f"{ASSETS_URL}/{REDOC_JS}", redoc_script, methods=["GET"])
    app.include_router(router)         # before the mount, so the script above is this one
    app.mount(ASSETS_URL, StaticFiles(packages=[(ASSETS_PACKAGE, "static")]),
              name="docs-assets")


@functools.cache
def _redoc_script() -> bytes:
    path = Path(str(importlib.resources.files(ASSETS_PACKAGE).joinpath("static", REDOC_JS)))
    return path.read_bytes().replace(REDOC_LOGO.encode(), EMPTY_PICTURE.encode())


def redoc_script() -> Response:
    """ReDoc's standalone script without its one request to another host."""
    return Response(_redoc_script(), media_type="text/javascript",
                    headers={"Cache-Control": "public, max-age=3600"})


def swagger_ui(request: Request) -> HTMLResponse:
    """Swagger UI: every route, its schema, and "Try it out" against this server."""
    return _this_server_only(get_swagger_ui_html(
        openapi_url=request.app.openapi_url, title=f"{request.app.title} API",
        swagger_js_url=f"{ASSETS_URL}/swagger-ui-bundle.js",
        swagger_css_url=f"{ASSETS_URL}/swagger-ui.css", swagger_favicon_url=FAVICON_URL,
        oauth2_redirect_url=None, swagger_ui_parameters=SWAGGER_UI_PARAMETERS))


def redoc(request: Request) -> HTMLResponse:
    """ReDoc: the same schema as one readable page."""
    return _this_server_only(get_redoc_html(
        openapi_url=request.app.openapi_url, title=f"{request.app.title} API",
        redoc_js_url=f"{ASSETS_URL}/redoc.standalone.js", redoc_favicon_url=FAVICON_URL,
        with_google_fonts=False))


def _this_server_only(page: HTMLResponse) -> HTMLResponse:
    page.headers["Content-Security-Policy"] = CONTENT_SECURITY_POLICY
    return page
