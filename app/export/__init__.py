"""Documents made from a design, below both faces (viewer and web).

- `report`: a `Cycle` as text, CSV and JSON.
- `files`: the mechanism as STL (mm) and GLB (m). One turn as offline HTML is
  `app.turn_recorder` (it owns a viser server; nothing here imports viser).
- `share`: share-link encoding (`share_path`, `share_query`).
"""
