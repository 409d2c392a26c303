"""`app.viewer.updates`: what the fast setters store and send is what viser's own setters
would (at the stored precision), and nothing is sent for an unchanged value."""

from __future__ import annotations

import contextlib
import io

import numpy as np
import pytest
import viser

from app.viewer.updates import SERIES_DTYPE, assign_array, assign_series


@pytest.fixture(scope="module")
def server():
    with contextlib.redirect_stdout(io.StringIO()):
        s = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        yield s
    finally:
        s.stop()


@contextlib.contextmanager
def sent_messages(server):
    interface = server.scene._websock_interface
    queue, sent = interface.queue_message, []
    interface.queue_message = lambda m: (sent.append(m), queue(m))[1]
    try:
        yield sent
    finally:
        del interface.queue_message


def test_an_array_is_stored_and_sent_at_the_handles_precision(server):
    lines = server.scene.add_line_segments("/t/lines", np.zeros((2, 2, 3)), (0, 0, 0))
    new = np.random.default_rng(0).random((3, 2, 3))         # float64, another shape
    with sent_messages(server) as sent:
        assert assign_array(lines, "points", new)
    assert lines.points.dtype == np.float32 and np.array_equal(lines.points,
                                                               new.astype(np.float32))
    (message,) = sent
    assert message.name == "/t/lines" and list(message.updates) == ["points"]
    wire = message.updates["points"]
    assert wire.dtype == np.float32 and np.array_equal(wire, lines.points)
    assert wire is not lines.points                          # a snapshot, not the stored one
    new[0, 0, 0] = 99.0                                      # the caller's array is not kept
    assert lines.points[0, 0, 0] != 99.0


def test_an_unchanged_array_sends_nothing(server):
    mesh = server.scene.add_batched_meshes_simple(
        "/t/batch", np.eye(3), np.array([[0, 1, 2]]), np.array([[1.0, 0, 0, 0]]),
        np.array([[1.0, 2.0, 3.0]]), lod="off")
    with sent_messages(server) as sent:
        assert not assign_array(mesh, "batched_positions", np.array([[1.0, 2.0, 3.0]]))
        # Equal once stored as float32: viser would not send it either.
        assert not assign_array(mesh, "batched_positions", np.array([[1.0, 2.0, 3.0 + 1e-12]]))
    assert sent == []


def test_a_pose_goes_through_visers_own_setter(server):
    frame = server.scene.add_frame("/t/frame")
    with sent_messages(server) as sent:
        assert assign_array(frame, "position", np.array([1.0, 2.0, 3.0]))
    assert [type(m).__name__ for m in sent] == ["SetPositionMessage"]
    assert np.allclose(frame.position, [1.0, 2.0, 3.0])


def test_chart_data_is_sent_as_float32_once(server):
    plot = server.gui.add_uplot((np.zeros(3), np.zeros(3)), ({"label": "x"}, {"label": "y"}))
    data = (np.arange(3.0), np.array([0.1, 0.2, 0.3]))
    with sent_messages(server) as sent:
        assert assign_series(plot, "data", data)
        assert not assign_series(plot, "data", tuple(a.copy() for a in data))
    (message,) = sent
    assert message.uuid == plot._impl.uuid and list(message.updates) == ["data"]
    assert all(a.dtype == SERIES_DTYPE for a in message.updates["data"])
    assert all(np.array_equal(a, b.astype(SERIES_DTYPE)) for a, b in zip(plot.data, data))
