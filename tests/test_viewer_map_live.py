"""The live sweep map, headless: it follows the design (newest wins, nothing queues up), its
read-outs cover every cell exactly as the panel prints them, and a pick sets both parameters.

Widgets are driven from Python; a pick is the text the map's click handler writes into the
hidden pick input (tests/browser/test_map_browser.py clicks a real one).
"""

from __future__ import annotations

import json
import re
import threading
import time

import numpy as np
import pytest
import viser
from map_helpers import shown_values

import app.viewer.explore as explore
from app.forces.sweep import force_sweep
from app.kinematics import PRESETS
from app.kinematics.sweep import sweep
from app.viewer.gui import label
from app.viewer.mapview import QUANTITIES, map_quantities

WAIT_S = 10.0
BASE = PRESETS["paper-prototype"]
X, Y = "hinge_angle_deg", "rod_length_mm"
X_RANGE, Y_RANGE, CELLS = (60.0, 90.0), (6.0, 14.0), (11, 9)


def click(button):
    for cb in button._impl.update_cb:
        cb(viser.GuiEvent(client=None, client_id=None, target=button))


def _compute(viewer, live=True):
    m = viewer.gui.map
    m.live.value = live
    m.x.param.value, m.y.param.value = label(X), label(Y)
    m.x.low.value, m.x.high.value = X_RANGE
    m.y.low.value, m.y.high.value = Y_RANGE
    m.x.cells.value, m.y.cells.value = CELLS
    click(m.compute)
    assert viewer.map_panel.job.wait_idle(WAIT_S)
    return viewer.map_panel.map


def _want(design):
    return sweep(design, X, np.linspace(*X_RANGE, CELLS[0]), Y, np.linspace(*Y_RANGE, CELLS[1]))


def _same_map(got, want):
    assert np.array_equal(got.reason, want.reason)
    assert map_quantities(got).keys() == map_quantities(want).keys()
    for quantity in map_quantities(want):
        assert np.allclose(getattr(got, quantity), getattr(want, quantity), equal_nan=True)


def _hover(viewer) -> dict:
    found = re.search(r'<script type="application/json" class="flaplab-map-data">(.*?)</script>',
                      viewer.gui.map.figure.content)
    return json.loads(found.group(1))


def test_a_live_map_recomputes_when_another_parameter_changes(viewer):
    _compute(viewer)
    viewer.gui.params["crank_radius_mm"].value = 2.0          # not an axis of this map
    assert viewer.map_panel.job.wait_idle(WAIT_S)
    design = viewer.room.design
    assert viewer.map_panel.map.base == design
    _same_map(viewer.map_panel.map, _want(design))
    assert viewer.gui.map.status.content.startswith(f"Live: {CELLS[0] * CELLS[1]} designs")
    assert "changed since" not in viewer.gui.map.marker.content


def test_a_live_map_ignores_its_own_axes(viewer):
    _compute(viewer)
    serial, figure = viewer.map_panel.job.serial, viewer.gui.map.figure.content
    viewer.gui.params[X].value = 80.0
    viewer.gui.params[Y].value = 8.0
    assert viewer.map_panel.job.serial == serial             # nothing to recompute
    assert viewer.gui.map.figure.content == figure
    ring = re.search(r"left:([\d.]+)%;top:([\d.]+)%", viewer.gui.map.marker.content)
    assert float(ring.group(1)) == pytest.approx(100 * (0.5 + 20 / 30 * 10) / 11, abs=0.01)
    assert float(ring.group(2)) == pytest.approx(100 * (1 - (0.5 + 2 / 8 * 8) / 9), abs=0.01)


def test_without_live_the_map_waits_for_compute(viewer):
    _compute(viewer, live=False)
    serial = viewer.map_panel.job.serial
    viewer.gui.params["crank_radius_mm"].value = 2.0
    assert viewer.map_panel.job.serial == serial
    assert "compute it again, or tick Live" in viewer.gui.map.marker.content
    viewer.gui.map.live.value = True                          # ticking it catches up
    assert viewer.map_panel.job.wait_idle(WAIT_S)
    _same_map(viewer.map_panel.map, _want(viewer.room.design))


def test_while_dragging_the_newest_design_wins_and_nothing_queues_up(viewer, monkeypatch):
    """Slider values arrive faster than maps are computed: each finished map is shown, of
    the values that came meanwhile only the newest is computed, and the last map shown is
    the one of the last design."""
    _compute(viewer)
    computed, gate = [], threading.Event()

    def slow_sweep(design, *args, **kwargs):
        computed.append(design.crank_radius_mm)
        if len(computed) == 1:
            gate.wait(WAIT_S)                 # held while the "drag" goes on
        return sweep(design, *args, **kwargs)

    monkeypatch.setattr(explore, "sweep", slow_sweep)
    drag = [1.55, 1.6, 1.65, 1.7, 1.75, 1.8, 1.85, 1.9]
    for value in drag:
        viewer.gui.params["crank_radius_mm"].value = value
        time.sleep(0.005)                 # the drag's pace: a value every 5 ms, not a wait
    gate.set()
    assert viewer.map_panel.job.wait_idle(WAIT_S)
    assert computed == [drag[0], drag[-1]]
    assert viewer.map_panel.map.base.crank_radius_mm == drag[-1]
    _same_map(viewer.map_panel.map, _want(viewer.room.design))


def test_hover_data_reads_out_every_cell_as_the_panel_prints_it(viewer):
    sm = _compute(viewer)
    data = _hover(viewer)
    nx, ny = CELLS
    assert (data["nx"], data["ny"]) == (nx, ny)
    assert data["xl"] == label(X) and data["yl"] == label(Y)
    assert data["x"] == [f"{v:.4g}" for v in sm.x_values]
    assert data["y"] == [f"{v:.4g}" for v in sm.y_values]
    assert data["pick"] == viewer.gui.map.pick._impl.uuid
    assert len(data["r"]) == nx * ny
    values = {name: shown_values(v) for name, _, v in data["q"]}
    assert [q[0] for q in data["q"]] == [q[0] for q in map_quantities(sm).values()]
    accepted = rejected = 0
    for row in range(ny):                 # image rows: the top one is the largest y
        iy = ny - 1 - row
        for ix in range(nx):
            k = row * nx + ix
            reason = data["rn"][ord(data["r"][k]) - 48]
            assert reason == sm.reason[iy, ix]
            for quantity, (name, _, fmt) in map_quantities(sm).items():
                if not reason:             # a rejected cell's read-out is its reason
                    assert values[name][k] == fmt.format(getattr(sm, quantity)[iy, ix])
            accepted += not reason
            rejected += bool(reason)
    assert accepted and rejected                           # both kinds are read out


def test_a_pick_sets_both_parameters_to_the_cells_values(viewer):
    sm = _compute(viewer)
    accepted = np.argwhere(sm.reason == "")
    iy, ix = accepted[3]
    grid = viewer.map_panel.request.grid
    viewer.gui.map.pick.value = f"cell {grid} {ix} {iy} 1700000000001"
    design = viewer.room.design
    assert getattr(design, X) == sm.x_values[ix] and getattr(design, Y) == sm.y_values[iy]
    assert viewer.room.snapshot.source == "map"
    assert viewer.gui.params[X].value == pytest.approx(sm.x_values[ix])
    assert viewer.gui.params[Y].value == pytest.approx(sm.y_values[iy])
    # The same cell again (a new click: another nonce) is no change; another cell is.
    viewer.gui.map.pick.value = f"cell {grid} {ix} {iy} 1700000000002"
    assert viewer.room.design == design
    iy, ix = accepted[-1]
    viewer.gui.map.pick.value = f"cell {grid} {ix} {iy} 1700000000003"
    assert (getattr(viewer.room.design, X), getattr(viewer.room.design, Y)) == (
        sm.x_values[ix], sm.y_values[iy])


def test_a_pick_of_a_cell_the_lab_cannot_show_says_why_and_keeps_the_design(viewer):
    m = viewer.gui.map
    m.live.value = False
    m.x.param.value, m.y.param.value = label("twist_c2_c3_deg"), label("twist_c1_c2_deg")
    m.x.low.value, m.x.high.value = 30.0, 150.0
    m.y.low.value, m.y.high.value = 30.0, 150.0
    m.x.cells.value, m.y.cells.value = CELLS
    click(m.compute)
    assert viewer.map_panel.job.wait_idle(WAIT_S)
    sm = viewer.map_panel.map
    moving = ("", "stroke-exceeded", "output-rotates", "no-flapping")
    cannot_turn = np.argwhere(~np.isin(sm.reason, moving))
    assert len(cannot_turn), "the map has a design that cannot turn"
    iy, ix = cannot_turn[0]
    before = viewer.room.design
    viewer.gui.map.pick.value = f"cell {viewer.map_panel.request.grid} {ix} {iy} 5"
    assert viewer.room.design == before
    assert f"({sm.reason[iy, ix]})" in viewer.gui.status.content
    assert "Refused: the map cell" in viewer.gui.status.content


def test_a_pick_of_a_cell_that_turns_but_fails_shows_it_failing(viewer):
    sm = _compute(viewer)
    moving = np.argwhere(np.isin(sm.reason, ("stroke-exceeded", "output-rotates", "no-flapping")))
    assert len(moving), "the map has a design that turns but fails"
    iy, ix = moving[0]
    viewer.gui.map.pick.value = f"cell {viewer.map_panel.request.grid} {ix} {iy} 6"
    failures = viewer.room.snapshot.cycle.failures
    assert [f.reason for f in failures][:1] == [sm.reason[iy, ix]]
    assert "cannot flap" in viewer.gui.status.content


@pytest.mark.parametrize("text", ["", "cell", "cell 1 2", "cell x 1 2 3", "cell 9 0 0 1",
                                  "cell 1 99 0 1", "cell 1 0 99 1", "rm -rf / 1 2 3"])
def test_a_pick_that_names_no_cell_of_this_map_changes_nothing(viewer, text):
    _compute(viewer)
    assert viewer.map_panel.request.grid == 1
    before = viewer.room.snapshot
    viewer.gui.map.pick.value = text
    assert viewer.room.snapshot is before


def test_a_pick_on_a_map_replaced_by_new_axes_is_ignored(viewer):
    _compute(viewer)
    old_grid = viewer.map_panel.request.grid
    _compute(viewer)                                   # Compute again: a new grid number
    assert viewer.map_panel.request.grid == old_grid + 1
    before = viewer.room.snapshot
    viewer.gui.map.pick.value = f"cell {old_grid} 0 0 7"
    assert viewer.room.snapshot is before


def test_a_live_map_coloured_by_a_force_computes_and_keeps_the_forces(viewer):
    _compute(viewer)
    assert "lift_to_weight" not in map_quantities(viewer.map_panel.map)
    viewer.gui.map.quantity.value = QUANTITIES["lift_to_weight"][0]     # live: forces now
    assert viewer.map_panel.job.wait_idle(WAIT_S)
    sm = viewer.map_panel.map
    assert map_quantities(sm).keys() == QUANTITIES.keys()
    assert viewer.map_panel.request.grid == 1                        # the same grid
    names = [q[0] for q in _hover(viewer)["q"]]
    assert names == [q[0] for q in QUANTITIES.values()]
    assert "lift-to-weight of accepted designs" in viewer.gui.map.figure.content
    viewer.gui.params["crank_radius_mm"].value = 1.8                   # follows, with forces
    assert viewer.map_panel.job.wait_idle(WAIT_S)
    got = viewer.map_panel.map
    assert got.base.crank_radius_mm == 1.8 and hasattr(got, "lift_to_weight")
    want = force_sweep(viewer.room.design, X, np.linspace(*X_RANGE, CELLS[0]), Y,
                       np.linspace(*Y_RANGE, CELLS[1]))
    _same_map(got, want)
