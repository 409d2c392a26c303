"""The Forces panel, headless: assign widgets in Python, compare what is shown with the core."""

from __future__ import annotations

import numpy as np
import pytest
import viser
from viewer_helpers import reset_viewer

from app.forces import JOINTS, solve_forces
from app.forces.sweep import force_sweep
from app.forces.synthesis import synthesize_lift
from app.kinematics import PRESETS
from app.viewer.forces import arrow_scales, arrow_table, nice_ceil
from app.viewer.forcetext import FORCE_PLOTS, PENDING, headline
from app.viewer.gui import label

WAIT_S = 20.0
BASE = PRESETS["paper-prototype"]


@pytest.fixture(scope="module")
def module_viewer():
    """One viewer for this module (starting and stopping one costs more than most tests)."""
    from app.rooms import Room
    from app.viewer import start_viewer

    v = start_viewer(Room(BASE), draw_unwatched=True)
    try:
        yield v
    finally:
        v.stop()


@pytest.fixture
def viewer(module_viewer):
    """The module's viewer, reset to a fresh one's state."""
    return reset_viewer(module_viewer)


def _set(viewer, name, value):
    """Set a design slider from Python and wait for the panel's background work."""
    viewer.gui.params[name].value = value
    assert viewer.forces.wait_idle(WAIT_S)


def _shown(viewer):
    return solve_forces(viewer.room.design, viewer.room.samples)


def _assert_plots_show(viewer, f):
    for key, spec in FORCE_PLOTS.items():
        for got, want in zip(viewer.gui.forces.plots[key].data, spec.data(f)):
            assert np.allclose(got, want, rtol=1e-6, atol=1e-12), key


def test_panel_shows_the_prototypes_forces_and_what_hover_takes(viewer):
    assert viewer.forces.wait_idle(WAIT_S)
    f = _shown(viewer)
    _assert_plots_show(viewer, f)
    h = viewer.gui.forces
    s = f.summary
    assert f"{s.motor_torque_peak_mn_m:.3g} mN·m" in h.figures.content
    assert f"{s.motor_power_mean_mw:.3g} mW" in h.figures.content
    assert f"c3 hinge **{1e3 * s.peak_reaction_n['c3']:.3g}**" in h.figures.content
    assert f"**{s.stroke_arc_chords:.2f} chords**" in h.validity.content
    assert "outside the model's range" in h.validity.content
    assert viewer.forces.wait_idle(WAIT_S)
    hz = synthesize_lift(BASE, 1.0, "crank_hz").value
    pp = synthesize_lift(BASE, 1.0, "rod_length_mm").flap_pp_deg
    text = h.headline.content
    assert text.startswith(f"**Lift {s.lift_to_weight:.2g} of its 1.6 g**")
    assert f"about **{hz:.0f} Hz** at this amplitude" in text
    assert f"about **{pp:.0f}°** peak-to-peak at 38 Hz" in text
    assert "beyond this lab's 0.1-100 Hz" in text


def test_a_slider_changes_every_number_of_the_panel(viewer):
    assert viewer.forces.wait_idle(WAIT_S)
    h = viewer.gui.forces
    before = (h.headline.content, h.figures.content, h.plots["torque"].data[1].copy())
    _set(viewer, "wing_chord_mm", 30.0)
    f = _shown(viewer)
    assert f.design.wing_chord_mm == 30.0
    _assert_plots_show(viewer, f)
    assert h.figures.content != before[1]
    assert not np.allclose(h.plots["torque"].data[1], before[2])
    assert viewer.forces.wait_idle(WAIT_S)
    assert h.headline.content != before[0]
    assert h.headline.content == headline(f, viewer.forces.hover)
    assert f"{f.summary.lift_to_weight:.2g}" in h.headline.content


def test_mass_sliders_move_the_torque_not_the_lift(viewer):
    assert viewer.forces.wait_idle(WAIT_S)
    lift = viewer.gui.forces.plots["lift"].data[1].copy()
    torque = viewer.gui.forces.plots["torque"].data[1].copy()
    motion = viewer.room.snapshot.cycle.flap_deg
    _set(viewer, "wing_areal_density_g_m2", 60.0)
    assert viewer.room.snapshot.cycle.flap_deg is motion       # the same motion, not solved
    assert np.allclose(viewer.gui.forces.plots["lift"].data[1], lift)
    assert np.abs(viewer.gui.forces.plots["torque"].data[1]).max() > np.abs(torque).max()
    _set(viewer, "vehicle_mass_g", 0.8)
    assert "of its 0.8 g" in viewer.gui.forces.headline.content


def test_forces_and_the_hover_synthesis_run_off_the_callback_thread(viewer, monkeypatch):
    import threading

    import app.viewer.forces as forces_module

    ran_in = []
    real_forces, real_lift = forces_module.forces_of, forces_module.synthesize_lift

    def forces_of(cycle):
        ran_in.append(("forces", threading.current_thread()))
        return real_forces(cycle)

    def synthesize(*args, **kwargs):
        ran_in.append(("hover", threading.current_thread()))
        return real_lift(*args, **kwargs)

    monkeypatch.setattr(forces_module, "forces_of", forces_of)
    monkeypatch.setattr(forces_module, "synthesize_lift", synthesize)
    monkeypatch.setattr(viewer.forces.cycle_job, "_compute", lambda cycle, _: forces_of(cycle))
    _set(viewer, "wing_chord_mm", 25.0)              # this thread stands for viser's callback
    assert {what for what, _ in ran_in} == {"forces", "hover"}
    assert all(t is not threading.current_thread() for _, t in ran_in), ran_in
    assert headline(_shown(viewer), None).endswith(PENDING)    # said while it works


def test_arrows_toggle_and_follow_the_crank_angle(viewer):
    arrows = viewer.forces.arrows
    assert not arrows.visible
    g = viewer.gui
    g.playing.value = False
    g.forces.show_arrows.value = True
    assert arrows.visible
    f = _shown(viewer)
    table = arrow_table(f, arrow_scales(f))
    assert viewer.forces.wait_idle(WAIT_S)
    g.crank_angle.value = 90.0
    assert np.allclose(arrows.points, table[90], atol=1e-4)
    # Each joint's arrow starts on its axis and points along its reaction force.
    for k, joint in enumerate(JOINTS):
        r = f.reactions[joint]
        assert np.allclose(arrows.points[k, 0], r.point_mm[90], atol=1e-4)
        d = arrows.points[k, 1] - arrows.points[k, 0]
        assert np.allclose(d / np.linalg.norm(d), r.force_n[90] / np.linalg.norm(r.force_n[90]),
                           atol=1e-4)
    joints, lift = arrow_scales(f)
    assert f"10 mm = {1e3 * 10 / joints:.3g} mN" in g.forces.arrow_note.content
    assert f"10 mm = {1e3 * 10 / lift:.3g} mN" in g.forces.arrow_note.content
    g.forces.show_arrows.value = False
    assert not arrows.visible


def test_arrow_scales_are_round_and_keep_arrows_short():
    f = solve_forces(BASE)
    for scale, top in zip(arrow_scales(f),
                          (max(np.linalg.norm(f.reactions[j].force_n, axis=1).max()
                               for j in JOINTS), np.abs(f.lift_n).max())):
        assert top * scale <= 20.0 + 1e-9
        per_10 = 10.0 / scale
        assert per_10 == nice_ceil(per_10)
    assert [nice_ceil(x) for x in (0.7, 1.0, 1.3, 3.0, 7.0, 0.012)] == [1, 1, 2, 5, 10, 0.02]


def test_map_colours_by_lift_to_weight(viewer):
    m = viewer.gui.map
    m.x.param.value, m.y.param.value = label("crank_hz"), label("wing_chord_mm")
    m.x.low.value, m.x.high.value = 20.0, 100.0
    m.y.low.value, m.y.high.value = 10.0, 40.0
    m.x.cells.value, m.y.cells.value = 5, 4
    m.quantity.value = "lift-to-weight"
    for cb in m.compute._impl.update_cb:
        cb(viser.GuiEvent(client=None, client_id=None, target=m.compute))
    assert viewer.map_panel.job.wait_idle(WAIT_S)
    want = force_sweep(BASE, "crank_hz", np.linspace(20, 100, 5), "wing_chord_mm",
                       np.linspace(10, 40, 4))
    assert np.allclose(viewer.map_panel.map.lift_to_weight, want.lift_to_weight)
    assert "lift-to-weight of accepted designs" in m.figure.content
    m.quantity.value = "flap peak-to-peak"       # a force map has the kinematic layers too
    assert "flap peak-to-peak of accepted designs" in m.figure.content


def test_a_rejected_change_keeps_the_last_forces(viewer):
    data = viewer.gui.forces.plots["power"].data[1].copy()
    viewer.propose("crank_radius_mm", 1e9)                    # no slider holds it
    assert viewer.room.design.crank_radius_mm == 1.5
    assert np.array_equal(viewer.gui.forces.plots["power"].data[1], data)


def test_force_charts_have_room_for_ticks_and_their_whole_axis_title():
    """At 100 Hz the torque and power axes showed one "0" and a cut title (issue 21): the
    chart leaves room for several ticks and for the rotated title (about 7 px a letter)."""
    from app.viewer.forces import PLOT_HEIGHT

    plot_area = PLOT_HEIGHT - 110                 # title, x axis and its label, legend
    for key, spec in FORCE_PLOTS.items():
        y = spec.axes[1]
        assert plot_area / y["space"] >= 5, key
        assert 7 * len(y["label"]) <= plot_area, key
