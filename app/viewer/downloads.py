"""The viewer's download buttons: one entry per file, made by the same functions as the API's.

The cycle documents come from `app.export.report`, the mechanism files and the HTML turn from
`app.export.files`; this table only names them and says what each button sends.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from ..export.files import mechanism_glb, mechanism_stl
from ..export.names import export_filename
from ..export.report import cycle_csv, cycle_json
from ..kinematics import Cycle, Design
from ..turn_recorder import TurnRecorder, cycle_html


@dataclass(frozen=True)
class Download:
    """One button: its label, hint, kind (its file name, as the export route names it:
    `app.export.names.export_filename`) and content.

    `content(cycle, crank_deg, recorder) -> bytes`.
    """

    label: str
    hint: str
    kind: str
    content: Callable[[Cycle, float, TurnRecorder], bytes]

    def name(self, design: Design, crank_deg: float) -> str:
        """The file name of this download of `design` at `crank_deg`."""
        return export_filename(self.kind, design, crank_deg)


DOWNLOADS: dict[str, Download] = {
    "csv": Download(
        "Cycle CSV", "One row per crank angle: angles, slides, tip paths and speeds, then "
        "the forces (motor torque and power, lift, joint reactions).",
        "csv", lambda c, _, __: cycle_csv(c).encode()),
    "json": Download(
        "Cycle JSON", "The design, summary, warnings, joint axes and every array of the cycle, "
        "with its forces.",
        "json", lambda c, _, __: cycle_json(c).encode()),
    "stl": Download(
        "STL at this angle", "The mechanism posed at the crank angle shown, one named solid "
        "per part, in mm.", "stl", lambda c, deg, _: mechanism_stl(c.design, deg)),
    "glb": Download(
        "GLB at this angle", "The mechanism posed at the crank angle shown, one named node "
        "per part, in metres (glTF).", "glb",
        lambda c, deg, _: mechanism_glb(c.design, deg)),
    "html": Download(
        "Animated HTML", "One crank turn as a self-contained page that plays offline.",
        "html",
        lambda c, _, rec: cycle_html(c.design, recorder=rec).encode()),
}
