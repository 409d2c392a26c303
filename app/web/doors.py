"""The public port's doors: which Host names it answers, and whose pages may change state.

- Host allow-list: a request (HTTP or websocket handshake) whose `Host` is not one of the
  allowed names, or names a port other than the public one, gets 400 `host-not-allowed`.
  This defeats DNS rebinding: a foreign page whose name resolves to this machine still
  sends its own name as Host. Defaults: the bound
  address, localhost, 127.0.0.1 and [::1]; `--allowed-host NAME` adds names (e.g. the name
  other machines use to reach this one).
- Origin check: a state-changing request (POST, PUT, PATCH, DELETE) or a websocket handshake
  that carries an `Origin` must come from this very origin (scheme, allowed host and port),
  else 403 `cross-origin`: a page on another site, or on another port of this machine (which
  SameSite cookies do not separate), cannot act here. No Origin means a non-browser client
  (curl, scripts): allowed.

Every absolute link the service writes uses an allowed host (`link_base`), never an
arbitrary Host header.
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from urllib.parse import urlsplit

from .limits import ASGIApp, Receive, Scope, Send

LOOPBACK_HOSTS = ("localhost", "127.0.0.1", "::1")
SAFE_METHODS = frozenset({"GET", "HEAD", "OPTIONS"})
WILDCARDS = ("0.0.0.0", "::", "")


def allowed_hosts(bound: str | None = None, extra: Iterable[str] = ()) -> frozenset[str]:
    """The host names to answer: loopback names, the bound address and `extra`.

    Args:
        bound: the address the public socket is bound to (a wildcard adds nothing).
        extra: more names or addresses (`--allowed-host`), with or without brackets.
    """
    names = {*LOOPBACK_HOSTS, *(normal_host(h) for h in extra)}
    if bound is not None and bound not in WILDCARDS:
        names.add(normal_host(bound))
    return frozenset(n for n in names if n)


def normal_host(text: str) -> str:
    """A host name as compared: lower case, no brackets, no trailing dot, no port."""
    host = text.strip().lower()
    if host.startswith("["):
        host = host[1:].partition("]")[0]
    elif host.count(":") == 1:
        host = host.partition(":")[0]
    return host.rstrip(".")


def split_host(header: str) -> tuple[str, str]:
    """(host, port text) of a Host header value or URL netloc; port "" when absent."""
    header = header.strip().lower()
    if header.startswith("["):
        host, _, rest = header[1:].partition("]")
        return host, rest.lstrip(":")
    if header.count(":") == 1:
        host, _, port = header.partition(":")
        return host.rstrip("."), port
    return header.rstrip("."), ""


def same_origin(origin: str, host_header: str, scheme: str = "http") -> bool:
    """Whether an Origin header names the origin a request with this Host reached."""
    parts = urlsplit(origin.strip())
    if parts.scheme not in ("http", "https") or not parts.netloc:
        return False
    default = {"http": "80", "https": "443"}
    o_host, o_port = split_host(parts.netloc)
    h_host, h_port = split_host(host_header)
    return (parts.scheme == scheme and o_host == h_host
            and (o_port or default[parts.scheme]) == (h_port or default[scheme]))


def link_base(host_header: str | None, allowed: frozenset[str], fallback: str,
              scheme: str = "http") -> str:
    """The base URL for absolute links: this request's Host if it is allowed, else
    `fallback` (the public URL printed at start). Ends with "/"."""
    if host_header and normal_host(host_header) in allowed:
        return f"{scheme}://{host_header.strip()}/"
    return fallback if fallback.endswith("/") else fallback + "/"


def allowed_ports(public_url: str) -> frozenset[str]:
    """The ports a Host header may name: the public URL's, or none (a reverse proxy on the
    scheme's default port names none)."""
    port = urlsplit(public_url).port
    return frozenset({""} | ({str(port)} if port else set()))


def host_allowed(host: str, names: frozenset[str], ports: frozenset[str] | None,
                 scope: Scope | None = None) -> bool:
    """Whether a Host header names an allowed host, and (when `ports` is given) one of the
    allowed ports or the port this connection reached (`scope["server"]`):
    `localhost:<anything>` is not this lab."""
    if normal_host(host) not in names:
        return False
    if ports is None:
        return True
    port = split_host(host)[1]
    server = (scope or {}).get("server") or (None, None)
    return port in ports or (server[1] is not None and port == str(server[1]))


class Doors:
    """Pure ASGI middleware: Host allow-list (400) and Origin check (403), for HTTP and
    websocket handshakes alike. A request with two Host or two Origin headers is refused
    (400 / 403): which one a later layer reads is not for a client to choose.

    Args:
        allowed: host names answered.
        ports: ports a Host header may name ("" for none); None: any.
    """

    def __init__(self, app: ASGIApp, allowed: frozenset[str],
                 ports: frozenset[str] | None = None):
        self.app = app
        self.allowed = allowed
        self.ports = ports

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        kind = scope["type"]
        if kind not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return
        names = [k.decode("latin-1").lower() for k, _ in scope["headers"]]
        headers = {k.decode("latin-1"): v.decode("latin-1") for k, v in scope["headers"]}
        host = headers.get("host", "")
        if names.count("host") > 1 or names.count("origin") > 1:
            status = 400 if names.count("host") > 1 else 403
            await _refuse(scope, send, status, "duplicate-header", (
                "This request carries two Host or two Origin headers; a browser sends one."))
            return
        if not host_allowed(host, self.allowed, self.ports, scope):
            await _refuse(scope, send, 400, "host-not-allowed", (
                f"This FlapLab does not answer to the name {host or '(none)'!r}. Open it "
                "with the address it printed when it started (the server's operator can "
                "allow more names with --allowed-host)."))
            return
        origin = headers.get("origin")
        acts = kind == "websocket" or scope.get("method", "GET") not in SAFE_METHODS
        scheme = "https" if scope.get("scheme") in ("https", "wss") else "http"
        if acts and origin is not None and not same_origin(origin, host, scheme):
            await _refuse(scope, send, 403, "cross-origin", (
                f"A page from {origin} cannot change anything in this FlapLab; open the lab "
                "itself to work in it."))
            return
        await self.app(scope, receive, send)


async def _refuse(scope: Scope, send: Send, status: int, reason: str, message: str) -> None:
    """Answer with a JSON error body: an HTTP response, or a websocket denial response (a
    plain 403 where the server cannot send one)."""
    body = json.dumps({"reason": reason, "message": message, "parameter": None}).encode()
    headers = [(b"content-type", b"application/json"),
               (b"content-length", str(len(body)).encode())]
    prefix = "http"
    if scope["type"] == "websocket":
        if "websocket.http.response" not in scope.get("extensions", {}):
            await send({"type": "websocket.close", "code": 1008, "reason": reason})
            return
        prefix = "websocket.http"
    await send({"type": f"{prefix}.response.start", "status": status, "headers": headers})
    await send({"type": f"{prefix}.response.body", "body": body})
