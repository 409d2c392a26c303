"""The viewer: the live mechanism in the browser (viser scene, sliders, trails, plots).

    >>> from app.rooms import Room
    >>> viewer = start_viewer(Room())            # doctest: +SKIP
    >>> viewer.address, viewer.stop()            # doctest: +SKIP
"""

from .gui import GuiHandles, make_gui
from .panel import Panel
from .playback import FPS
from .viewer import DEFAULT_SLOWDOWN, PANELS, Viewer, start_viewer

__all__ = ["DEFAULT_SLOWDOWN", "FPS", "PANELS", "GuiHandles", "Panel", "Viewer", "make_gui",
           "start_viewer"]
