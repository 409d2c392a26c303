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
from ..kinematics import Cycle, Design, DesignError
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


class DownloadBusy(DesignError):
    """The lab's bounded queue of heavy work is full: this download is refused at once (its
    button shows why, as for a design that has no such export)."""

    def __init__(self, message: str):
        Exception.__init__(self, message)          # "busy" is no reason of the design's
        self.reason, self.message, self.parameter = "busy", message, None
        self.crank_deg = self.joint = None


# Runs one download's work. The process that serves the lab sets it to its bounded heavy
# queue (`app.server.heavy_downloads`), which raises `DownloadBusy` when full; by default the
# work runs at once.
def run_heavy(work: Callable[[], bytes]) -> bytes:
    return work()


def _queued(content: Callable[[Cycle, float, TurnRecorder], bytes]
            ) -> Callable[[Cycle, float, TurnRecorder], bytes]:
    return lambda c, deg, rec: run_heavy(lambda: content(c, deg, rec))   # looked up per call


DOWNLOADS: dict[str, Download] = {
    "csv": Download(
        "Cycle CSV", "One row per crank angle: angles, slides, tip paths and speeds, then "
        "the forces (motor torque and power, lift, joint reactions).",
        "csv", _queued(lambda c, _, __: cycle_csv(c).encode())),
    "json": Download(
        "Cycle JSON", "The design, summary, warnings, joint axes and every array of the cycle, "
        "with its forces.",
        "json", _queued(lambda c, _, __: cycle_json(c).encode())),
    "stl": Download(
        "STL at this angle", "The mechanism posed at the crank angle shown, one named solid "
        "per part, in mm.", "stl",
        _queued(lambda c, deg, _: mechanism_stl(c.design, deg))),
    "glb": Download(
        "GLB at this angle", "The mechanism posed at the crank angle shown, one named node "
        "per part, in metres (glTF).", "glb",
        _queued(lambda c, deg, _: mechanism_glb(c.design, deg))),
    "html": Download(
        "Animated HTML", "One crank turn as a self-contained page that plays offline.",
        "html",
        _queued(lambda c, _, rec: cycle_html(c.design, recorder=rec).encode())),
}
