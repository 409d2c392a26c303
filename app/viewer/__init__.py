"""The viewer: the live mechanism in the browser (viser scene, sliders, trails, plots).

    >>> from app.state import SharedDesign
    >>> viewer = start_viewer(SharedDesign())   # doctest: +SKIP
    >>> viewer.port, viewer.stop()               # doctest: +SKIP
"""

from .gui import GuiHandles, make_gui
from .viewer import DEFAULT_SLOWDOWN, FPS, Viewer, free_port, start_viewer

__all__ = ["DEFAULT_SLOWDOWN", "FPS", "GuiHandles", "Viewer", "free_port", "make_gui",
           "start_viewer"]
