"""viser's browser client, served as files the lab's Content-Security-Policy can allow.

viser 1.1.1 ships its client as one `index.html` whose only script is inline: it decodes a
base-88 blob, decompresses it with a zstd WebAssembly module (itself inline, gzipped) and
inserts the result as an inline `<style>` and an inline module `<script>`. A page built that
way needs `script-src 'unsafe-inline'`, which would also let any HTML a widget shows run its
`onerror=` handlers. So the lab unpacks the bundle once, in Python, and serves its parts as
files under `CLIENT_PREFIX/<viser version>/`:

- `client.css`, `client.js` (the module viser would have inserted), `zstd.wasm` (the module
  viser's loader publishes as `globalThis.__viserZstdWasm` for the client's own decoders);
- `boot.js`, FlapLab's loader: it first removes the query parameters with which a link could
  point the client elsewhere (`websocket`: another server's GUI rendered in the lab's origin;
  `playbackPath`: a recording fetched from anywhere), then compiles the wasm and imports the
  client. The page itself (`/r/<id>/`) also redirects such links to the plain address
  (`app.web.pages`), and `connect-src 'self'` refuses any foreign socket in the browser.

tests/test_security_headers.py checks the unpacking against the installed viser (a viser
upgrade that changes its loader fails a test, not the page).
"""

from __future__ import annotations

import functools
import gzip
import html
import re
from dataclasses import dataclass

import viser
import zstandard
from fastapi import APIRouter, HTTPException
from fastapi.responses import Response

from .. import compat

CLIENT_PREFIX = "/viser-client"
#: Query parameters of viser's page that make it load from elsewhere (removed by boot.js).
FOREIGN_SOURCE_QUERIES = ("websocket", "playbackPath")
#: viser's base-88 alphabet (its loader's `A`).
_ALPHABET = ("!#$%()*+,-./0123456789:;=?@ABCDEFGHIJKLMNOPQRSTUVWXYZ[\\]^_"
             "abcdefghijklmnopqrstuvwxyz{|}~")
_DIGIT = {c: i for i, c in enumerate(_ALPHABET)}
_TYPES = {"client.css": "text/css; charset=utf-8",
          "client.js": "text/javascript; charset=utf-8",
          "boot.js": "text/javascript; charset=utf-8", "zstd.wasm": "application/wasm"}
_IMMUTABLE = "public, max-age=31536000, immutable"    # the version is in the path
#: Two patches of the client, each checked (another viser fails `client_files()`, not
#: silently). viser's client instantiates its Gaussian-splat sorter (an embind module, whose set-up
#: compiles JavaScript from strings) when it loads. Under a policy without 'unsafe-eval' that
#: fails, and the rejected promise is reported as an error of the page. FlapLab shows no
#: splats: the patch marks the failure handled (splats would still fail, with an error, when
#: used).
SORTER_LOAD = "hne=fetch(nz).then(e=>e.arrayBuffer()).then(e=>tz({wasmBinary:e}));"
SORTER_LOAD_PATCHED = SORTER_LOAD + "hne.catch(()=>{});"
#: viser's slider passes `disabled` to its slider but not to the number box beside it, so a
#: follower of a review could type into a disabled slider's box (and be refused). The patch
#: gives the box the slider's `disabled` (`a` in the slider's component).
SLIDER_BOX = ("size:`xs`,min:o,max:s,hideControls:!0,step:l??void 0,decimalScale:c,"
              "style:{width:`3rem`}")
SLIDER_BOX_PATCHED = SLIDER_BOX.replace("hideControls:!0,", "hideControls:!0,disabled:a,")
#: (text viser's client has exactly once, what it becomes)
CLIENT_PATCHES = ((SORTER_LOAD, SORTER_LOAD_PATCHED), (SLIDER_BOX, SLIDER_BOX_PATCHED))

BOOT_JS = """// FlapLab's loader of viser's client (app/web/viser_client.py).
(function () {
  "use strict";
  var url = new URL(window.location.href), changed = false;
  %(strip)s.forEach(function (name) {
    if (url.searchParams.has(name)) { url.searchParams.delete(name); changed = true; }
  });
  if (changed) {
    window.history.replaceState(window.history.state, "", url.pathname + url.search + url.hash);
  }
  var base = document.currentScript.src.replace(/boot\\.js$/, "");
  WebAssembly.compileStreaming(fetch(base + "zstd.wasm")).then(function (module) {
    globalThis.__viserZstdWasm = module;
    return import(base + "client.js");
  }).catch(function (err) { console.error("FlapLab: viser's client did not load:", err); });
})();
"""


@dataclass(frozen=True)
class ClientFiles:
    """viser's unpacked client."""

    version: str
    head: str          # the page's <head> content before the loader script
    css: bytes
    js: bytes
    wasm: bytes

    def path(self, name: str) -> str:
        return f"{CLIENT_PREFIX}/{self.version}/{name}"


def _base88(text: str) -> bytes:
    """viser's loader's `de`: 5 characters to 4 bytes, a short tail to fewer."""
    out = bytearray()
    whole = len(text) - len(text) % 5
    for start in range(0, whole, 5):
        value = 0
        for char in text[start:start + 5]:
            value = value * 88 + _DIGIT[char]
        out += value.to_bytes(4, "big")
    tail = text[whole:]
    if tail:
        value = 0
        for char in tail:
            value = value * 88 + _DIGIT[char]
        out += value.to_bytes(len(tail) - 1, "big")
    return bytes(out)


@functools.cache
def client_files() -> ClientFiles:
    """Unpack the installed viser's `client/build/index.html`."""
    page = compat.client_page_path().read_text()
    tag = re.search(r"<script([^>]*)>(.*?)</script>", page, re.S)
    if tag is None:
        raise RuntimeError("viser's client page has no loader script")
    data = dict(re.findall(r'data-(\w+)="([^"]*)"', tag.group(1)))
    style, code = int(data["ss"]), int(data["cs"])
    bundle = zstandard.ZstdDecompressor().decompress(
        _base88(html.unescape(data["p"])), max_output_size=style + code)
    wasm = re.search(r'const gzWasm="((?:[^"\\]|\\.)*)"', tag.group(2))
    if wasm is None or len(bundle) != style + code:
        raise RuntimeError("viser's client loader is not the one FlapLab knows")
    js = bundle[style:].decode()
    for text, patched in CLIENT_PATCHES:
        if js.count(text) != 1:
            raise RuntimeError(f"viser's client is not the one FlapLab patches: {text!r}")
        js = js.replace(text, patched)
    packed = wasm.group(1).encode().decode("unicode_escape")
    return ClientFiles(viser.__version__, page[page.index("<head>") + 6:tag.start()],
                       bundle[:style], js.encode(), gzip.decompress(_base88(packed)))


@functools.cache
def boot_js() -> bytes:
    strip = "[" + ", ".join(f'"{name}"' for name in FOREIGN_SOURCE_QUERIES) + "]"
    return (BOOT_JS % {"strip": strip}).encode()


def client_file(version: str, name: str) -> Response:
    """GET one of the client's files (404 for another version or name)."""
    files = client_files()
    if version != files.version or name not in _TYPES:
        raise HTTPException(404, detail={"reason": "not-found", "parameter": None,
                                         "message": "No such file of viser's client."})
    body = {"client.css": files.css, "client.js": files.js, "zstd.wasm": files.wasm,
            "boot.js": boot_js()}[name]
    return Response(body, media_type=_TYPES[name], headers={"Cache-Control": _IMMUTABLE})


def build_router() -> APIRouter:
    router = APIRouter(include_in_schema=False)
    router.add_api_route(CLIENT_PREFIX + "/{version}/{name}", client_file, methods=["GET"])
    return router
