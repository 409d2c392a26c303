"""Documents made from a design, below both faces (viewer and web).

- `report`: a `Cycle` as text, CSV and JSON.
- `files`: the mechanism as STL (mm) and GLB (m), one turn as offline HTML (`TurnRecorder`).
- `share`: share-link encoding (`share_path`, `share_query`).
"""
