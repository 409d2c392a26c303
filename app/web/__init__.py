"""The web service: FastAPI on one public port (landing page, viewer proxy, REST API, exports).

    app = create_app(rooms)     # a RoomRegistry; app.server.run does this and serves it

Public helpers: `share_query(design)` / `share_path(design)` give a design's link,
`design_from_query(params)` reads one back; `app.export.files` makes the STL / GLB files,
`app.turn_recorder` the HTML turn.
"""

from .app import create_app
from .share import design_from_query, share_path, share_query

__all__ = ["create_app", "design_from_query", "share_path", "share_query"]
