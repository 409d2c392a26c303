"""Small HTML pages for browsers: notices (a full lab, a closed room, an invalid link) and the
share page, all in the site's style (static/style.css). Text is escaped here; links and
forms are built from values the service made, never from raw request text."""

from __future__ import annotations

from collections.abc import Sequence
from html import escape

from fastapi.responses import HTMLResponse

HEAD = """<!doctype html>
<html lang="en">
<head>
  <meta charset="utf-8">
  <meta name="viewport" content="width=device-width, initial-scale=1">
  <title>{title} - FlapLab</title>
  <link rel="stylesheet" href="/static/style.css">
  <link rel="icon" href="/static/favicon.svg" type="image/svg+xml">
</head>
<body>
  <header><h1>FlapLab</h1><p class="tagline">{title}</p></header>
  <main>
"""
TAIL = """  </main>
  <footer>FlapLab &middot; <a href="/about">about</a> &middot; <a href="/docs">API</a></footer>
</body>
</html>
"""


#: Response header that carries an error page's reason code (as JSON errors carry "reason").
REASON_HEADER = "X-FlapLab-Reason"


def notice_page(title: str, sentences: Sequence[str], status: int = 200,
                links: Sequence[tuple[str, str]] = (), reason: str | None = None,
                headers: dict | None = None) -> HTMLResponse:
    """A page of plain sentences and links (label, href), e.g. 'The lab is full'.

    Args:
        title: the headline (also the tab title).
        sentences: paragraphs of plain text (escaped).
        status: the HTTP status.
        links: (label, href) pairs shown as button-like cards (both escaped).
        reason: the error's reason code, shown small and sent as `X-FlapLab-Reason`.
    """
    body = "".join(f"    <p>{escape(s)}</p>\n" for s in sentences)
    if reason:
        body += f'    <p class="note">Reason: <code>{escape(reason)}</code></p>\n'
        headers = {REASON_HEADER: reason, **(headers or {})}
    if links:
        cards = "".join(f'      <a class="card primary" href="{escape(href)}"><h2>'
                        f"{escape(label)} &rarr;</h2></a>\n" for label, href in links)
        body += f'    <section class="cards">\n{cards}    </section>\n'
    html = HEAD.format(title=escape(title)) + body + TAIL
    return HTMLResponse(html, status_code=status,
                        headers={"Cache-Control": "no-store", **(headers or {})})


def post_page(title: str, sentences: Sequence[str], action: str, button: str) -> HTMLResponse:
    """A page that POSTs to `action` at once (script) or when its button is pressed (no
    script): how a GET link asks for a change without making it itself."""
    body = "".join(f"    <p>{escape(s)}</p>\n" for s in sentences)
    body += (f'    <form method="post" action="{escape(action)}" id="go">\n'
             f'      <button type="submit" class="card primary"><h2>{escape(button)} '
             "&rarr;</h2></button>\n    </form>\n"
             "    <script>document.getElementById('go').submit();</script>\n")
    html = HEAD.format(title=escape(title)) + body + TAIL
    return HTMLResponse(html, headers={"Cache-Control": "no-store"})
