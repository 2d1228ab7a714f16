"""The tuner's page server without a browser: what reaches it over the websocket (well
formed, wrong values, garbage) and the command line's errors."""

from __future__ import annotations

import math
import os
import signal
import socket
import struct
import subprocess
import sys
import time
import urllib.request

import msgspec
import pytest
import zstandard

pytestmark = pytest.mark.gl


@pytest.fixture(scope="module")
def app(tuner):
    from rastergen.tune.app import TuneApp

    page = TuneApp(tuner, port=0)
    yield page
    page.close()


class Client:
    """A raw viser websocket client: sends client messages, decodes the server's."""

    def __init__(self, port: int) -> None:
        import viser
        from websockets.sync.client import connect

        self.ws = connect(
            f"ws://127.0.0.1:{port}",
            subprotocols=[f"viser-v{viser.__version__}"],
            max_size=None,
        )
        # a client's events reach the callbacks once it has sent its camera
        self.send(
            {
                "type": "ViewerCameraMessage",
                "wxyz": [1.0, 0.0, 0.0, 0.0],
                "position": [3.0, 3.0, 3.0],
                "fov": 1.0,
                "near": 0.01,
                "far": 100.0,
                "image_height": 600,
                "image_width": 800,
                "look_at": [0.0, 0.0, 0.0],
                "up_direction": [0.0, 0.0, 1.0],
            }
        )

    def send(self, message: dict) -> None:
        self.ws.send(msgspec.msgpack.encode(message))

    def messages(self, seconds: float = 1.0) -> list[dict]:
        """What the server sent in the next ``seconds``."""
        out: list[dict] = []
        end = time.monotonic() + seconds
        while (left := end - time.monotonic()) > 0:
            try:
                frame = self.ws.recv(timeout=left)
            except TimeoutError:
                break
            n, m = struct.unpack("<QQ", frame[:16])
            body = zstandard.ZstdDecompressor().decompress(frame[16 : 16 + m], max_output_size=n)
            out += msgspec.msgpack.decode(body)["messages"]
        return out

    def close(self) -> None:
        self.ws.close()


def _update(uuid: str, value) -> dict:
    return {"type": "GuiUpdateMessage", "uuid": uuid, "updates": {"value": value}}


def _uuid(handle) -> str:
    return handle._impl.uuid


def test_the_page_is_served_with_the_scene_and_the_controls(app):
    with urllib.request.urlopen(app.url, timeout=10) as r:
        assert r.status == 200 and b"<html" in r.read().lower()
    c = Client(app.port)
    try:
        kinds = {m["type"] for m in c.messages(2.0)}
    finally:
        c.close()
    # the scene (meshes, frustums, the curve, the gizmo) and the GUI reach a new tab
    assert {"GlbMessage", "CameraFrustumMessage", "TransformControlsMessage"} <= kinds
    assert "GuiImageMessage" in kinds or any("Image" in k for k in kinds)


def test_an_edit_in_one_tab_reaches_the_state_and_the_other_tab(app, tuner):
    a, b = Client(app.port), Client(app.port)
    try:
        a.messages(1.5), b.messages(1.5)
        tuner.select(1)
        tuner.settle()  # the page shows waypoint 1 before the tab edits it, as a user sees
        wp = tuner.path.waypoints[1]
        new = [wp.x + 0.5, wp.y - 0.25, wp.z + 0.75]
        a.send(_update(_uuid(app.pos), new))
        seen = b.messages(2.5)
        got = [m for m in seen if m["type"] == "GuiUpdateMessage" and m["uuid"] == _uuid(app.pos)]
        assert got and list(got[-1]["updates"]["value"]) == pytest.approx(new)
        tuner.settle()
        assert [tuner.path.waypoints[1].x, tuner.path.waypoints[1].y] == pytest.approx(new[:2])
        # and the moved frustum (and the gizmo) follow in the other tab
        moved = [m for m in seen if m["type"] == "SetPositionMessage"]
        assert any(list(m["position"]) == pytest.approx(new) for m in moved), moved
    finally:
        a.close(), b.close()
        tuner.start_label(tuner.starts[0].label)


def test_wrong_values_get_an_error_in_the_page_and_change_nothing(app, tuner):
    c = Client(app.port)
    try:
        c.messages(1.0)
        before = list(tuner.path.waypoints)
        for handle, value, problem in (
            (app.pitch, math.nan, "pitch_deg: nan"),
            (app.pos, [1e9, 0.0, 0.0], "x: 1000000000.0; allowed: a finite number"),
            (app.pass_dd, "zzz", "live pass 'zzz'"),
            (app.gsd, -3.0, "target GSD: -3.0"),
        ):
            c.send(_update(_uuid(handle), value))
            notes = [m for m in c.messages(1.5) if m["type"] == "NotificationShowMessage"]
            assert notes and problem in notes[-1]["props"]["body"], (problem, notes)
            assert problem in app.errors.content
        assert tuner.path.waypoints == before
        assert tuner.pass_name != "zzz"
    finally:
        c.close()


def test_garbage_on_the_websocket_closes_that_connection_only(app):
    from websockets.exceptions import ConnectionClosed

    bad = Client(app.port)
    bad.ws.send(os.urandom(64))
    with pytest.raises(ConnectionClosed):
        for _ in range(50):
            bad.ws.recv(timeout=0.2)
    good = Client(app.port)
    try:
        assert good.messages(1.0)  # a new tab still gets the page's state
    finally:
        good.close()
    with urllib.request.urlopen(app.url, timeout=10) as r:
        assert r.status == 200


# -- the command line ------------------------------------------------------------------


def _tune(*args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "rastergen", "tune", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def test_cli_errors_exit_2_and_name_the_problem(tune_config, tmp_path):
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        r = _tune(str(tune_config), "--port", str(port), "--workdir", str(tmp_path))
    assert r.returncode == 2
    assert f"--port: {port} on 127.0.0.1 is already in use" in r.stderr
    bad = tmp_path / "bad.yaml"
    bad.write_text("kind: uav_survey\nrings: many\n")
    r = _tune(str(tune_config), "--plan", str(bad), "--port", "0", "--workdir", str(tmp_path))
    assert r.returncode == 2 and "bad.yaml: line 2: rings: got 'many'" in r.stderr
    broken = tmp_path / "broken.yaml"
    broken.write_text("render: {width: -5}\n")
    r = _tune(str(broken), "--port", "0")
    assert r.returncode == 2 and "render.width" in r.stderr


def test_cli_serves_the_page_until_interrupted(tune_config, tmp_path):
    proc = subprocess.Popen(
        [sys.executable, "-m", "rastergen", "tune", str(tune_config), "--port", "0"],
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        url = None
        deadline = time.monotonic() + 180
        assert proc.stdout is not None
        while url is None and time.monotonic() < deadline:
            line = proc.stdout.readline()
            if not line:
                break
            if "rastergen tune: open " in line:
                url = line.split("open ", 1)[1].split()[0]
        assert url is not None and url.startswith("http://127.0.0.1:")
        with urllib.request.urlopen(url, timeout=10) as r:
            assert r.status == 200
        proc.send_signal(signal.SIGINT)
        assert proc.wait(60) in (0, 130)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def test_play_flies_the_timeline_and_the_heat_map_colours_the_surface(app, tuner):
    import numpy as np

    from rastergen.tune.live import HEAT

    c = Client(app.port)
    try:
        c.messages(0.5)
        c.send(_update(_uuid(app.play), True))  # a click
        time.sleep(1.5)
        u = tuner.timeline
        assert u is not None and u > 0
        c.send(_update(_uuid(app.play), True))  # a second click stops it
        time.sleep(0.5)
        stopped = tuner.timeline
        time.sleep(0.5)
        assert tuner.timeline == stopped
        cam = tuner.live_camera()
        assert not np.allclose(cam.center, tuner.path.waypoints[0].position)
    finally:
        c.close()
        tuner.select(0)
    r = tuner.refresh_metrics()
    colours = np.asarray(app.heat.colors)
    # every sample's colour is its heat class's, and the facade pass reaches the target
    want = np.array([col for _, col in HEAT], np.uint8)[r.heat[app._heat_idx]]
    np.testing.assert_array_equal(colours, want)
    assert (r.heat >= 2).any() and (r.heat == 0).any()


def test_the_gizmo_moves_and_aims_the_selected_waypoint(app, tuner):
    from rastergen.cameras.poses import rotation_from_angles
    from rastergen.tune.app import _quat

    c = Client(app.port)
    try:
        c.messages(0.5)
        tuner.select(2)
        tuner.settle()
        R = rotation_from_angles(30.0, -20.0, 0.0)  # world -> camera
        wxyz = [float(v) for v in _quat(R)]
        c.send(
            {
                "type": "TransformControlsUpdateMessage",
                "name": "/gizmo",
                "wxyz": wxyz,
                "position": [1.5, -9.0, 4.0],
            }
        )
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and tuner.path.waypoints[2].x != 1.5:
            time.sleep(0.05)
        wp = tuner.path.waypoints[2]
        assert (wp.x, wp.y, wp.z) == (1.5, -9.0, 4.0)
        assert wp.yaw_deg == pytest.approx(30.0, abs=1e-9)
        assert wp.pitch_deg == pytest.approx(-20.0, abs=1e-9)
    finally:
        c.close()
        tuner.start_label(tuner.starts[0].label)
