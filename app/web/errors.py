"""Every error answer of the service has one shape: {"reason", "message", "parameter"}.

A rejected design is HTTP 422 with the core's reason code and sentence (`DesignError`); a
request pydantic refuses is 422 with reason `invalid-parameter` (a field) or `invalid-request`
(the body itself); a full heavy pool is 429 `busy` with a Retry-After header; other HTTP
errors carry a reason derived from their status.

A browser (its Accept prefers text/html) that asks for a path nothing serves (404) or with a
method the path does not take (405) gets a plain page saying the same (`app.web.html`); any
other client gets the JSON.

A method a path does not serve is 405 with an Allow header naming every method of the path
(all its routes, not only the first that matched), and OPTIONS on any served path is 204 with
that Allow header.
"""

from __future__ import annotations

from http import HTTPStatus
from typing import Any

from fastapi import FastAPI, HTTPException, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse, Response
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.routing import Match, Mount
from starlette.staticfiles import StaticFiles

from ..kinematics import DesignError, parameter_range, parameter_words
from ..kinematics.design import parameter_names
from .heavy import Busy
from .html import notice_page

#: Reasons the service adds to the core's `REASONS`.
SERVICE_REASONS = ("invalid-request", "body-too-large", "not-found", "method-not-allowed",
                   "read-only", "invalid-token", "busy", "internal-error",
                   "lab-full", "host-not-allowed", "cross-origin")


_STATUS_REASONS = {400: "invalid-request", 404: "not-found", 405: "method-not-allowed",
                   413: "body-too-large"}


def error_body(reason: str, message: str, parameter: str | None = None) -> dict[str, Any]:
    return {"reason": reason, "message": message, "parameter": parameter}


def design_rejected(err: DesignError) -> HTTPException:
    """The 422 for a design the core rejected, with its reason, sentence and parameter."""
    return HTTPException(422, detail=err.as_dict())


def bad_parameter(parameter: str, message: str) -> HTTPException:
    return HTTPException(422, detail=error_body("invalid-parameter", message, parameter))


def install_error_handlers(app: FastAPI) -> None:
    """Make every 4xx of `app` (including pydantic's 422s) carry a reason."""
    app.add_exception_handler(StarletteHTTPException, _http_error)
    app.add_exception_handler(RequestValidationError, _validation_error)
    app.add_exception_handler(Busy, _busy)


async def _busy(request: Request, exc: Exception) -> JSONResponse:
    retry = exc.retry_after_s if isinstance(exc, Busy) else 1
    return JSONResponse(error_body("busy", str(exc)), status_code=429,
                        headers={"Retry-After": str(retry)})


HTTP_METHODS = ("GET", "HEAD", "POST", "PUT", "PATCH", "DELETE")


def allowed_methods(request: Request) -> list[str]:
    """Every method some route fully serves at this request's path, and OPTIONS (static
    files: GET and HEAD)."""
    scope = request.scope     # as the app saw it (a mount changes root_path on the way in)
    scope = {**scope, "root_path": scope.get("app_root_path", scope.get("root_path", ""))}
    routes = request.app.router.routes
    if any(isinstance(r, Mount) and isinstance(r.app, StaticFiles)
           and r.matches(scope)[0] is Match.FULL for r in routes):
        return ["GET", "HEAD", "OPTIONS"]
    methods = [m for m in HTTP_METHODS
               if any(r.matches({**scope, "method": m})[0] is Match.FULL for r in routes)]
    if "GET" in methods and "HEAD" not in methods:      # app.web.head: HEAD runs as GET
        methods.insert(methods.index("GET") + 1, "HEAD")
    return methods + ["OPTIONS"]


async def _http_error(request: Request, exc: StarletteHTTPException) -> Response:
    if exc.status_code == 405:
        methods = allowed_methods(request)
        allow = {"Allow": ", ".join(methods)}
        if request.method == "OPTIONS":
            return Response(status_code=204, headers=allow)
        body = error_body("method-not-allowed", f"{request.method} is not served at "
                          f"{request.url.path}; it takes {allow['Allow']}.")
        return _answer(request, body, 405, {**(exc.headers or {}), **allow})
    detail = exc.detail
    if not (isinstance(detail, dict) and "reason" in detail):
        status = HTTPStatus(exc.status_code)
        reason = _STATUS_REASONS.get(exc.status_code, status.phrase.lower().replace(" ", "-"))
        message = str(detail) if detail and detail != status.phrase else status.description
        if exc.status_code == 404:
            message = f"Nothing is served at {request.url.path}."
        detail = error_body(reason, message)
    return _answer(request, detail, exc.status_code, exc.headers)


def wants_html(request: Request) -> bool:
    """Whether the client prefers an HTML page to JSON (a browser's Accept does; curl's
    `*/*`, httpx's and a JSON client's do not: a tie goes to JSON)."""
    def quality(kinds: tuple[str, ...]) -> float:
        best = 0.0
        for part in request.headers.get("accept", "").split(","):
            kind, _, params = part.strip().partition(";")
            if kind.strip().lower() not in kinds:
                continue
            q = 1.0
            for param in params.split(";"):
                key, _, value = param.strip().partition("=")
                if key == "q":
                    try:
                        q = float(value)
                    except ValueError:
                        q = 0.0
            best = max(best, q)
        return best
    return quality(("text/html",)) > quality(("application/json", "application/*", "*/*"))


def _answer(request: Request, body: dict[str, Any], status: int,
            headers: dict[str, str] | None) -> Response:
    """The error as JSON, or for a browser as a plain page saying the same (app.web.html)."""
    if not wants_html(request) or status not in (404, 405):
        return JSONResponse(body, status_code=status, headers=headers)
    title = "Nothing here" if status == 404 else "Not the way to open this"
    sentences = [body["message"]]
    if request.url.path == "/r" or request.url.path.startswith("/r/"):
        sentences.append("A room's address is /r/ followed by its id and a slash, as in the "
                         "link you were given.")
    return notice_page(title, sentences, status, links=[("Open the lab", "/"),
                                                        ("About FlapLab", "/about")],
                       reason=body["reason"], headers=dict(headers or {}))


async def _validation_error(request: Request, exc: RequestValidationError) -> JSONResponse:
    errors = exc.errors()
    first = errors[0] if errors else {"loc": (), "msg": "invalid request", "type": ""}
    body = validation_sentence(first)
    body["errors"] = [{"loc": [str(p) for p in e.get("loc", ())], "msg": str(e.get("msg", "")),
                       "type": str(e.get("type", ""))} for e in errors[:20]]
    return JSONResponse(body, status_code=422)


def validation_sentence(error: dict[str, Any]) -> dict[str, Any]:
    """Turn one pydantic error into {"reason", "message", "parameter"}."""
    loc = [p for p in error.get("loc", ()) if p not in ("body", "query", "path")]
    name = str(loc[0]) if loc and isinstance(loc[0], str) else None
    kind = str(error.get("type", ""))
    if name is None:
        return error_body("invalid-request", _body_sentence(kind, error))
    if kind == "extra_forbidden":
        return error_body("invalid-parameter", f"{name} is not a parameter of this request; "
                          f"design parameters are {', '.join(parameter_names())}.", name)
    rng = parameter_range(name) if name in parameter_names() else None
    if rng is not None and kind in ("greater_than_equal", "less_than_equal", "finite_number",
                                    "float_type", "float_parsing"):
        return error_body("invalid-parameter", f"The {parameter_words(name)} must be a number "
                          f"from {rng.min:g} to {rng.max:g} {rng.unit}, not {_shown(error)}.",
                          name)
    bound = _bound_sentence(name, kind, error)
    if bound:
        return error_body("invalid-parameter", bound, name)
    if kind == "literal_error":
        expected = error.get("ctx", {}).get("expected", "one of the listed values")
        return error_body("invalid-parameter", f"{name} must be {expected}, not "
                          f"{_shown(error)}.", name)
    return error_body("invalid-parameter", f"{name}: {error.get('msg', 'invalid value')} "
                      f"(got {_shown(error)}).", name)


def _bound_sentence(name: str, kind: str, error: dict[str, Any]) -> str | None:
    ctx = error.get("ctx", {})
    if kind == "greater_than_equal":
        return f"{name} must be at least {ctx.get('ge')}, not {_shown(error)}."
    if kind == "less_than_equal":
        return f"{name} must be at most {ctx.get('le')}, not {_shown(error)}."
    if kind in ("int_type", "int_parsing", "int_from_float"):
        return f"{name} must be a whole number, not {_shown(error)}."
    if kind in ("float_type", "float_parsing", "finite_number"):
        return f"{name} must be a finite decimal number, not {_shown(error)}."
    if kind in ("bool_type", "bool_parsing"):
        return f"{name} must be true or false, not {_shown(error)}."
    return None


def _body_sentence(kind: str, error: dict[str, Any]) -> str:
    if kind == "missing":
        return "The request needs a JSON body (an object of parameter names and values)."
    if kind == "json_invalid":
        return "The request body is not valid JSON."
    if kind in ("model_attributes_type", "dict_type", "model_type"):
        return "The request body must be a JSON object of parameter names and values."
    return f"The request is not valid: {error.get('msg', 'unknown error')}."


def _shown(error: dict[str, Any]) -> str:
    if "input" not in error:
        return "nothing"
    text = repr(error["input"])
    return text if len(text) <= 40 else text[:37] + "..."
