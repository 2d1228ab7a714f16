"""``rastergen tune``'s web page: a viser app over a ``TuneSession``.

viser (the nerfstudio team's library for 3D in the browser) serves the page and keeps
every tab in step: the scene and the controls live on the server, so a change made
in one tab shows in all of them. The 3D view holds the prepared building in its city
(base-colour textures reduced to ``TEXTURE_PX``; the spall reliefs behind the cut-outs
are left out), the path as a smooth curve, a frustum per waypoint (red: too close,
below the ground or inside something; the curve's segments through the building or an
obstacle in red), a gizmo on the selected waypoint, and a coverage heat map (the
inspectable surface samples coloured by ``rastergen.tune.live.HEAT``).

Controls: the start plan, load and save (names inside the working folder), the
selected waypoint's position, yaw, pitch and field of view, insert, append and delete,
the live pass, the timeline and play, the home position for ``.plan`` files, and the
dataset of this path. Every callback catches its errors: a bad value or file shows a
red notification in the page that sent it and the state stays as it was.
"""

from __future__ import annotations

import functools
import logging
import math
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import trimesh
import viser
import viser.transforms as vtf
from PIL import Image

from rastergen.cameras.poses import PlanError, angles_from_rotation
from rastergen.core.colour import linear_to_srgb
from rastergen.dataset.writer import atomic_write
from rastergen.errors import RastergenError
from rastergen.tune import files
from rastergen.tune.files import MAX_FILE_BYTES
from rastergen.tune.gl import Latest
from rastergen.tune.live import HEAT, LIVE_PASSES, Refresh, metrics_markdown
from rastergen.tune.path import CURVE_SAMPLES, MAX_WAYPOINTS
from rastergen.tune.session import JobState, TuneSession

log = logging.getLogger(__name__)

#: longest side of a texture in the 3D view (px)
TEXTURE_PX = 256
#: most surface samples drawn by the heat map
HEAT_POINTS = 60_000
#: JPEG quality of the live view
LIVE_JPEG_QUALITY = 90
#: play: timeline steps per second
PLAY_FPS = 15.0
RED, YELLOW, DARK = (220, 30, 30), (250, 200, 0), (30, 30, 30)


def _quat(R_world_to_cam: np.ndarray) -> np.ndarray:
    """viser's wxyz of a camera frame (OpenCV axes, as viser's frustums use)."""
    return vtf.SO3.from_matrix(np.asarray(R_world_to_cam, np.float64).T).wxyz


def _vfov(cam) -> float:
    """A camera's vertical field of view (radians), as viser's frustums take it."""
    return 2 * math.atan((cam.height / 2) / cam.K[1, 1])


def _mesh_visual(mesh) -> trimesh.Trimesh:
    m = mesh.material
    tm = trimesh.Trimesh(mesh.vertices, mesh.faces.astype(np.int64), process=False)
    if m.base_color_map is not None and len(mesh.uvs) == len(mesh.vertices):
        img = np.asarray(m.base_color_map)[..., :3]
        h, w = img.shape[:2]
        s = min(1.0, TEXTURE_PX / max(h, w))
        if s < 1.0:
            img = cv2.resize(
                img, (max(1, round(w * s)), max(1, round(h * s))), interpolation=cv2.INTER_AREA
            )
        material = trimesh.visual.material.SimpleMaterial(image=Image.fromarray(img))
        tm.visual = trimesh.visual.TextureVisuals(uv=mesh.uvs, material=material)
    else:
        rgb = (np.clip(linear_to_srgb(np.asarray(m.base_color[:3])), 0, 1) * 255).astype(np.uint8)
        tm.visual = trimesh.visual.ColorVisuals(tm, face_colors=np.append(rgb, 255))
    return tm


def _set(handle: Any, value: Any) -> None:
    """Set a control's value (viser sends it to every tab)."""
    handle.value = value


class TuneApp:
    """The page of one ``TuneSession`` on a viser server (module docstring)."""

    def __init__(self, session: TuneSession, host: str = "127.0.0.1", port: int = 8080) -> None:
        self.session = session
        self.server = viser.ViserServer(host=host, port=port, label="rastergen tune", verbose=False)
        self.port = self.server.get_port()
        self.host = host
        self._local = threading.local()  # set while the server itself updates a control
        self._playing = threading.Event()
        self.frames_sent = 0
        self._frustums: list[Any] = []
        self._path_lock = threading.Lock()
        # encoding and sending happen on the sender thread: the OpenGL thread goes on
        # with the next frame meanwhile (the newest image wins)
        self._sender: Latest[np.ndarray] = Latest(self._send, "rastergen-tune-send")
        self._build_scene()
        self._build_gui()
        s = session.listeners
        s.path.append(self._on_path)
        s.live.append(self._on_live)
        s.metrics.append(self._on_metrics)
        s.job.append(self._on_job)
        self._on_path(list(range(len(session.path.waypoints))), True)
        session.request_live()
        session.request_metrics(0.0)

    @property
    def url(self) -> str:
        host = "127.0.0.1" if self.host in ("0.0.0.0", "::") else self.host
        if ":" in host:  # an IPv6 address
            host = f"[{host}]"
        return f"http://{host}:{self.port}/"

    def close(self) -> None:
        self._playing.clear()
        self._sender.close()
        for lst in vars(self.session.listeners).values():
            for cb in list(lst):
                if getattr(cb, "__self__", None) is self:
                    lst.remove(cb)
        with self._path_lock:  # a page update under way ends before the server does
            self.server.stop()

    # -- error handling --------------------------------------------------------------
    def _guard(self, fn: Callable[[Any], Any]) -> Callable[[Any], None]:
        """``fn`` as a callback: skipped while the server sets the control itself; any
        error becomes a notification in the page that sent the event."""

        def run(event: Any) -> None:
            if getattr(self._local, "quiet", False):
                return
            try:
                fn(event)
            except (RastergenError, ValueError, TypeError, KeyError, IndexError) as err:
                self.notify(event, "Not done", str(err))
            except Exception as err:  # never lets a callback take the server down
                log.exception("tuner: callback failed")
                self.notify(event, "Internal error", f"{type(err).__name__}: {err}")

        return run

    def notify(self, event: Any, title: str, body: str) -> None:
        self.errors.content = f"**{title}:** {body}"
        clients = [event.client] if getattr(event, "client", None) is not None else []
        for c in clients or list(self.server.get_clients().values()):
            c.add_notification(
                title, body, color="red", with_close_button=True, auto_close_seconds=10.0
            )

    def _quiet(self, fn: Callable[[], None]) -> None:
        """Set controls from the state without their callbacks running."""
        self._local.quiet = True
        try:
            fn()
        finally:
            self._local.quiet = False

    # -- the 3D view ---------------------------------------------------------------------
    def _build_scene(self) -> None:
        sc = self.server.scene
        sc.set_up_direction("+z")
        sc.world_axes.visible = False
        for k, mesh in enumerate(self.session.scene.meshes):
            if mesh.inside_spall:
                continue
            sc.add_mesh_trimesh(f"/scene/m{k:04d}", _mesh_visual(mesh), cast_shadow=False)
        lo, hi = self.session.bounds
        centre = (lo + hi) / 2
        self.server.initial_camera.position = tuple(
            centre + np.array([-0.9, -1.6, 0.9]) * float((hi - lo).max()) * 1.5
        )
        self.server.initial_camera.look_at = tuple(centre)
        self.server.initial_camera.up = (0.0, 0.0, 1.0)  # a new tab starts on the building
        # the gizmo carries the selected camera's frame: drag to move it, turn a ring to
        # aim it (yaw and pitch follow; roll stays 0, as everywhere in the tuner)
        self.gizmo = sc.add_transform_controls("/gizmo", scale=1.5, depth_test=False)
        self.gizmo.on_update(self._guard(self._on_gizmo))
        surf = self.session.surface
        step = max(1, math.ceil(len(surf.points) / HEAT_POINTS))
        self._heat_idx = np.arange(0, len(surf.points), step)
        self._heat_pts = (surf.points[self._heat_idx] + 0.03 * surf.normals[self._heat_idx]).astype(
            np.float32
        )
        self.heat = sc.add_point_cloud(
            "/heat",
            self._heat_pts,
            np.tile(np.array(HEAT[0][1], np.uint8), (len(self._heat_idx), 1)),
            point_size=max(0.06, self.session.scoring.spacing_m * 0.9),
            point_shape="square",
            visible=False,
        )

    # -- controls --------------------------------------------------------------------
    def _build_gui(self) -> None:
        gui, s = self.server.gui, self.session
        g = self._guard
        gui.add_markdown("**rastergen tune**: drag the gizmo, click a frustum to select it")
        self.errors = gui.add_markdown("")
        with gui.add_folder("Live view"):
            self.live = gui.add_image(
                np.zeros((*reversed(s.live_size), 3), np.uint8),
                label="live",
                format="jpeg",
                jpeg_quality=LIVE_JPEG_QUALITY,
            )
            self.pass_dd = gui.add_dropdown("pass", LIVE_PASSES, initial_value=s.pass_name)
            self.pass_dd.on_update(g(lambda e: s.set_pass(self.pass_dd.value)))
            n = max(1, len(s.path.waypoints) - 1)
            self.time = gui.add_slider("timeline", 0.0, float(n), 0.01, 0.0)
            self.time.on_update(g(lambda e: s.set_timeline(self.time.value)))
            self.play = gui.add_button("Play", icon=viser.Icon.PLAYER_PLAY)
            self.play.on_click(g(self._on_play))
        with gui.add_folder("Waypoint"):
            self.index = gui.add_number("selected", 0, min=0, max=MAX_WAYPOINTS - 1, step=1)
            self.index.on_update(g(lambda e: s.select(int(self.index.value))))
            self.pos = gui.add_vector3("position", (0.0, 0.0, 0.0), step=0.1)
            self.pos.on_update(g(lambda e: s.move(s.selected, self.pos.value)))
            self.yaw = gui.add_slider("yaw", -180.0, 180.0, 0.5, 0.0)
            self.yaw.on_update(g(lambda e: s.update(s.selected, yaw_deg=self.yaw.value)))
            self.pitch = gui.add_slider("pitch", -90.0, 90.0, 0.5, 0.0)
            self.pitch.on_update(g(lambda e: s.update(s.selected, pitch_deg=self.pitch.value)))
            lo, hi = s.path.hfov_limits
            self.hfov = gui.add_slider(
                "fov",
                round(lo, 2),
                round(hi, 2),
                0.1,
                round(s.path.default_hfov, 2),
                disabled=hi - lo < 0.05,
                hint="horizontal field of view (deg); fixed for a prime lens",
            )
            self.hfov.on_update(g(lambda e: s.update(s.selected, hfov_deg=self.hfov.value)))
            b = gui.add_button_group("edit", ("insert", "append", "delete"))
            b.on_click(g(self._on_edit))
            self.warnings = gui.add_markdown("")
        with gui.add_folder("Metrics"):
            self.gsd = gui.add_number(
                "target GSD mm/px", s.targets.gsd_mm, min=0.01, max=1000.0, step=0.01
            )
            self.gsd.on_update(g(lambda e: s.set_target_gsd(self.gsd.value)))
            self.metrics = gui.add_markdown("scoring...")
            self.heat_cb = gui.add_checkbox("coverage heat map", False)
            self.heat_cb.on_update(g(lambda e: setattr(self.heat, "visible", self.heat_cb.value)))
            gui.add_markdown(
                " ".join(f"<span style='color:rgb{c}'>&#9632;</span> {n}" for n, c in HEAT)
            )
        with gui.add_folder("Plan files"):
            labels = [p.label for p in s.starts]
            self.start = gui.add_dropdown("start from", labels, initial_value=labels[0])
            self.start.on_update(g(lambda e: s.start_label(self.start.value)))
            self.fname = gui.add_text("file", "path.plan", hint="inside the working folder")
            row = gui.add_button_group("file action", ("load", "save"))
            row.on_click(g(self._on_file))
            self.upload = gui.add_upload_button(
                "Upload a plan",
                hint=".yaml, .csv or .plan, at most 4 MiB: kept in the working folder",
            )
            self.upload.on_upload(g(self._on_upload))
            lat, lon, alt = s.home
            self.home = gui.add_vector3("home lat/lon/alt", (lat, lon, alt), step=1e-6)
            self.home.on_update(g(lambda e: s.set_home(*self.home.value)))
            self.saved = gui.add_markdown("")
        with gui.add_folder("Dataset"):
            self.ds_name = gui.add_text("name", "tune")
            self.ds_go = gui.add_button("Generate dataset", disabled=s.config.dataset is None)
            self.ds_go.on_click(g(lambda e: s.start_dataset(self.ds_name.value)))
            self.ds_stop = gui.add_button("Stop", disabled=True)
            self.ds_stop.on_click(g(lambda e: s.stop_dataset()))
            self.ds_bar = gui.add_progress_bar(0.0)
            self.ds_text = gui.add_markdown(
                "" if s.config.dataset is not None else "the config has no dataset section"
            )

    # -- events from the page ---------------------------------------------------------
    def _on_gizmo(self, event: Any) -> None:
        s = self.session
        R = vtf.SO3(np.asarray(self.gizmo.wxyz, np.float64)).as_matrix().T  # world -> camera
        yaw, pitch, _roll = angles_from_rotation(R)
        x, y, z = (float(v) for v in self.gizmo.position)
        s.update(s.selected, x=x, y=y, z=z, yaw_deg=yaw, pitch_deg=pitch)

    def _on_edit(self, event: Any) -> None:
        s, what = self.session, event.target.value
        if what == "insert":
            s.insert(s.selected)
        elif what == "append":
            s.insert(len(s.path.waypoints))
        else:
            s.delete(s.selected)

    def _on_file(self, event: Any) -> None:
        s, what = self.session, event.target.value
        if what == "load":
            path = s.load(self.fname.value)
            self.saved.content = f"loaded `{path.name}`"
        else:
            path = s.save(self.fname.value)
            self.saved.content = f"saved `{path.relative_to(s.workdir.resolve())}`"

    def _on_upload(self, event: Any) -> None:
        """An uploaded plan file: kept in the working folder under its base name (checked
        like any name the page sends; ``name-1.csv`` and so on where another file has the
        name: nothing there is overwritten), then loaded."""
        got = self.upload.value
        if len(got.content) > MAX_FILE_BYTES:
            raise PlanError(
                f"{got.name}: {len(got.content)} bytes; allowed: at most {MAX_FILE_BYTES}"
            )
        name = Path(got.name).name
        target = files.inside(self.session.workdir, name)
        stem, suffix, k = target.stem, target.suffix, 0
        while target.exists() and target.read_bytes() != got.content:  # never overwrite
            k += 1
            name = f"{stem}-{k}{suffix}"
            target = files.inside(self.session.workdir, name)
        atomic_write(target, lambda p: p.write_bytes(got.content))
        self.session.load(name)
        _set(self.fname, name)
        self.saved.content = f"uploaded and loaded `{name}`"

    def _on_play(self, event: Any) -> None:
        if self._playing.is_set():
            self._playing.clear()
            return
        self._playing.set()
        threading.Thread(target=self._fly, name="rastergen-tune-play", daemon=True).start()

    def _fly(self) -> None:
        s = self.session
        n = len(s.path.waypoints)
        u = s.timeline if s.timeline is not None and s.timeline < n - 1 else 0.0
        try:
            while self._playing.is_set() and n > 1:
                with s.lock:
                    n = len(s.path.waypoints)
                    a = s.path.at(min(u, n - 1))
                    b = s.path.at(min(u + 0.05, n - 1))
                step_m = float(np.linalg.norm(a.position - b.position)) / 0.05
                du = s.flight.speed_m_s / PLAY_FPS / max(step_m, 1e-3)
                u = min(u + min(du, 1.0), n - 1.0)
                s.set_timeline(u)
                self._quiet(functools.partial(_set, self.time, u))
                if u >= n - 1:
                    break
                time.sleep(1.0 / PLAY_FPS)
        finally:
            self._playing.clear()

    # -- state -> page -----------------------------------------------------------------
    def _frustum(self, i: int, wp, color) -> Any:
        s = self.session
        cam = s.path.camera_of(wp)
        h = self.server.scene.add_camera_frustum(
            f"/path/wp{i:04d}",
            fov=_vfov(cam),
            aspect=cam.width / cam.height,
            scale=0.5,
            color=color,
            wxyz=_quat(cam.R),
            position=wp.position,
        )
        h.on_click(functools.partial(self._select_clicked, i=i))
        return h

    def _select_clicked(self, event: Any, i: int) -> None:
        self._guard(lambda e: self.session.select(i))(event)

    def _colour(self, i: int, bad, sel: int) -> tuple[int, int, int]:
        return RED if i in bad.waypoints else YELLOW if i == sel else DARK

    def _on_path(self, changed: list[int], structural: bool) -> None:
        with self._path_lock:  # the announcing thread and the constructor
            self._draw_path(changed, structural)

    def _draw_path(self, changed: list[int], structural: bool) -> None:
        s = self.session
        with s.lock:
            wps = list(s.path.waypoints)
            bad, sel = s.problems, s.selected
            # the curve and its red segments change with edits only (not a selection)
            curve = s.path.curve() if changed or structural else None
        sc = self.server.scene
        with self.server.atomic():
            if structural:  # indices moved: draw every frustum anew
                for h in self._frustums:
                    h.remove()
                self._frustums = [self._frustum(i, wp, DARK) for i, wp in enumerate(wps)]
            else:
                for i in changed:
                    cam = s.path.camera_of(wps[i])
                    h = self._frustums[i]
                    h.position, h.wxyz = wps[i].position, _quat(cam.R)
                    h.fov = _vfov(cam)
            for i, h in enumerate(self._frustums):
                want = self._colour(i, bad, sel)
                if tuple(h.color) != want:
                    h.color = want
            if curve is not None:
                sc.add_spline_catmull_rom(
                    "/path/curve",
                    curve if len(curve) > 1 else np.repeat(curve, 2, axis=0),
                    tension=0.0,
                    thickness=0.05,
                    color=(20, 90, 220),
                    visible=len(curve) > 1,  # one waypoint: no path to draw
                )
                k = CURVE_SAMPLES
                red = [
                    (curve[j * k + m], curve[j * k + m + 1]) for j in bad.segments for m in range(k)
                ]
                segs = np.array(red, np.float32).reshape(-1, 2, 3)
                sc.add_line_segments(
                    "/path/bad",
                    segs if len(segs) else np.zeros((1, 2, 3), np.float32),
                    RED,
                    thickness=0.12,
                    visible=bool(len(segs)),
                )
            wp = wps[sel]
            self.gizmo.position = wp.position
            self.gizmo.wxyz = _quat(s.path.camera_of(wp).R)

            def controls() -> None:
                _set(self.index, sel)
                _set(self.pos, (wp.x, wp.y, wp.z))
                _set(self.yaw, round(wp.yaw_deg, 3))
                _set(self.pitch, round(wp.pitch_deg, 3))
                _set(self.hfov, round(wp.hfov_deg, 3))
                self.time.max = float(max(1, len(wps) - 1))
                msgs = bad.messages()
                more = f" (and {len(msgs) - 12} more)" if len(msgs) > 12 else ""
                self.warnings.content = (
                    "<span style='color:#d00'>" + "<br>".join(msgs[:12]) + more + "</span>"
                    if msgs
                    else f"{len(wps)} waypoints, no problems"
                )

            self._quiet(controls)

    def _on_live(self, image: np.ndarray) -> None:
        self._sender.put(image)

    def _send(self, image: np.ndarray) -> None:
        self.live.image = image
        self.frames_sent += 1

    def _on_metrics(self, r: Refresh) -> None:
        self.metrics.content = metrics_markdown(r.metrics, self.session.targets) + (
            f"\n\n<small>{r.scored} views scored again in {r.seconds * 1000:.0f} ms</small>"
        )
        colors = np.array([c for _, c in HEAT], np.uint8)[r.heat[self._heat_idx]]
        self.heat.colors = colors

    def _on_job(self, job: JobState) -> None:
        total = max(job.total, 1)
        _set(self.ds_bar, 100.0 * job.done / total)
        self.ds_stop.disabled = job.state != "running"
        self.ds_go.disabled = job.state == "running"
        text = f"{job.state}: {job.done}/{job.total} frames"
        if job.out:
            text += f" into `{job.out}`"
        if job.message:
            text += f"; {job.message}"
        self.ds_text.content = text
