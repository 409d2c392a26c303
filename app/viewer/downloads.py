"""The viewer's download buttons: one entry per file, made by the same functions as the API's.

The cycle documents come from `app.export.report`, the mechanism files and the HTML turn from
`app.export.files`; this table only names them and says what each button sends.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from ..export.files import TurnRecorder, cycle_html, mechanism_glb, mechanism_stl
from ..export.report import cycle_csv, cycle_json
from ..kinematics import Cycle


@dataclass(frozen=True)
class Download:
    """One button: its label, hint, file name and content.

    `content(cycle, crank_deg, recorder) -> bytes`; `name(crank_deg) -> str`.
    """

    label: str
    hint: str
    name: Callable[[float], str]
    content: Callable[[Cycle, float, TurnRecorder], bytes]


def _posed(ext: str) -> Callable[[float], str]:
    return lambda crank_deg: f"flaplab-mechanism-{round(crank_deg) % 360:03d}deg.{ext}"


DOWNLOADS: dict[str, Download] = {
    "csv": Download(
        "Cycle CSV", "One row per crank angle: angles, slides, tip paths and speeds, then "
        "the forces (motor torque and power, lift, joint reactions).",
        lambda _: "flaplab-cycle.csv", lambda c, _, __: cycle_csv(c).encode()),
    "json": Download(
        "Cycle JSON", "The design, summary, warnings, joint axes and every array of the cycle, "
        "with its forces.",
        lambda _: "flaplab-cycle.json", lambda c, _, __: cycle_json(c).encode()),
    "stl": Download(
        "STL at this angle", "The mechanism posed at the crank angle shown, one named solid "
        "per part, in mm.", _posed("stl"), lambda c, deg, _: mechanism_stl(c.design, deg)),
    "glb": Download(
        "GLB at this angle", "The mechanism posed at the crank angle shown, one named node "
        "per part, in metres (glTF).", _posed("glb"),
        lambda c, deg, _: mechanism_glb(c.design, deg)),
    "html": Download(
        "Animated HTML", "One crank turn as a self-contained page that plays offline.",
        lambda _: "flaplab-cycle.html",
        lambda c, _, rec: cycle_html(c.design, recorder=rec).encode()),
}
