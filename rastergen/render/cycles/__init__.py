"""The ``cycles`` backend: Blender Cycles (path tracing on the CPU) behind the same
``Renderer`` interface as the raster backend.

Blender runs as a Python module (``bpy`` 4.5 LTS, the optional extra
``rastergen[cycles]``). bpy 4.5 is built against numpy 1.x while rastergen's own
environment has numpy 2, so Blender lives in its own Python 3.11 environment and a
long-lived worker process (``worker.py``, bpy and numpy only) does the rendering; this
process translates the ``Scene`` into files once per scene (meshes with their UVs and
normals, every texture, the sky as an equirectangular radiance image, the sun) and
sends the worker one camera per frame; a scene with the same meshes under
another sun or sky (the next survey) sends only the new sky and sun. The worker's
Python is, in order:
``$RASTERGEN_BLENDER_PYTHON``, ``<repo>/.venv-cycles/bin/python`` (made by
``scripts/bootstrap.sh`` with ``RASTERGEN_CYCLES=1``), or this interpreter if it can
import ``bpy``.

What matches the raster backend: the same meshes, UVs, labels and damage textures;
PBR texture sets as Principled BSDF inputs (base colour x factor, glTF roughness /
metal channels, tangent-space normal maps); spall holes cut by the same test of the spall
field (its four nearest texels interpolated bilinearly, as ``shaders/common/cut.glsl``;
a transparent mix) with the relief and the rebar cylinders behind; the crack
distance fields evaluated by the same test as ``shaders/common/crack.glsl`` in shader
nodes (the four corner texels, bilinear offsets and width factors, the corner and feet
guards), darkening the image by the opening's depth profile, lightening the chipped
lips, roughening both and labelling crack at the same local widths; the sun (its
direction, irradiance, a 0.53 degree disc) and the same analytic sky as an
environment image; the same intrinsics and pose (sensor fit and lens shift give K
exactly); linear radiance tone-mapped by the raster backend's exposure, ACES curve
and sRGB encoding. Labels come from AOVs of a second render with one sample per
pixel through a 0.01-pixel box filter, so a label pixel is the surface point at the
pixel centre; depth is z along the optical axis computed from the position AOV.
Not translated: lens distortion (refused); the crack's normal tilt. The worker imports
nothing of rastergen: the constants it shares with the shaders (damage ids, crack-field
constants) come in ``scene.json``.
"""

from __future__ import annotations

import contextlib
import importlib.util
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import cv2
import numpy as np

from rastergen.cameras import Camera
from rastergen.constants import GLASS_TRANSMISSION, worker_constants
from rastergen.core.colour import tonemap_srgb8
from rastergen.core.sky import Sky, Sun, sky_radiance
from rastergen.errors import EnvironmentProblem
from rastergen.labels import PAPER_COMPONENT_LUT, SceneClass
from rastergen.render.frame import PASSES, Frame, RenderError, check_passes
from rastergen.render.windows import cell_meshes, room_meshes
from rastergen.scene import Scene, SceneMesh

_WORKER = Path(__file__).with_name("worker.py")
INSTALL_HINT = (
    "the Cycles backend needs Blender as a Python module (bpy 4.5, Python 3.11, numpy < 2) "
    "in its own environment: run scripts/bootstrap.sh with RASTERGEN_CYCLES=1 (makes "
    ".venv-cycles), or pip install 'rastergen[cycles]' into a Python 3.11 environment and "
    "set RASTERGEN_BLENDER_PYTHON to its python"
)


def blender_python() -> str | None:
    """The interpreter that runs the worker, or None (see the module docstring)."""
    env = os.environ.get("RASTERGEN_BLENDER_PYTHON")
    if env:
        return env if Path(env).exists() else None
    local = Path(__file__).resolve().parents[3] / ".venv-cycles" / "bin" / "python"
    if local.exists():
        return str(local)
    try:
        if importlib.util.find_spec("bpy") is not None:
            return sys.executable
    except (ImportError, ValueError):
        pass
    return None


#: the raster backend's output transform (``shaders/common/tonemap.glsl``), shared
_tonemap = tonemap_srgb8


def _sky_image(scene: Scene, width: int | None = None) -> np.ndarray:
    """(H, W, 3) float32 equirectangular radiance of the scene's sky, in Blender's
    environment mapping (u = 0.5 - atan2(y, x) / 2 pi, v = atan2(z, |xy|) / pi + 0.5),
    row 0 at the top. Default width: 512 for a cloudless sky (smooth), 2048 with clouds
    (0.18 deg a pixel: the finest cloud octave, ~2 deg overhead, keeps its shape)."""
    if width is None:
        width = 2048 if scene.sky.cloud_cover > 0 else 512
    h = width // 2
    u = (np.arange(width) + 0.5) / width
    v = 1 - (np.arange(h) + 0.5) / h
    phi = (u - 0.5) * 2 * np.pi
    theta = (v - 0.5) * np.pi
    pp, tt = np.meshgrid(phi, theta)
    dirs = np.stack([np.cos(tt) * np.cos(pp), -np.cos(tt) * np.sin(pp), np.sin(tt)], -1)
    return sky_radiance(scene.sky, scene.sun, dirs).astype(np.float32)


BUILDING = int(SceneClass.BUILDING)


def traced_meshes(meshes: tuple[SceneMesh, ...]) -> list[SceneMesh]:
    """The meshes the path tracer gets: the scene's, then the rooms behind the window
    panes as real surfaces (``rastergen.render.windows``: one box per grid cell, and per
    pane what stands at its window; the rooms the raster backend draws by interior
    mapping), after the scene's own meshes."""
    panes = [m for m in meshes if m.room is not None]
    if not panes:
        return list(meshes)
    building = np.stack(
        [
            np.min([m.vertices.min(0) for m in meshes if m.scene_class == BUILDING], 0),
            np.max([m.vertices.max(0) for m in meshes if m.scene_class == BUILDING], 0),
        ]
    )
    cells: dict[int, list[SceneMesh]] = {}
    for m in panes:
        assert m.room is not None
        cells.setdefault(m.room.cell, []).append(m)
    out = list(meshes)
    for cell in sorted(cells):
        out.extend(cell_meshes(cells[cell], building))
    for m in panes:
        out.extend(room_meshes(m))
    return out


def export_scene(scene: Scene, folder: Path) -> None:
    """Write ``scene`` for the worker: meshes.npz, textures as PNG, scene.json (with the
    constants it shares with rastergen: ``rastergen.constants.worker_constants``)."""
    arrays: dict[str, np.ndarray] = {}
    specs: list[dict] = []
    written: dict[int, str] = {}

    def image(arr: np.ndarray, stem: str, key: object = None) -> str:
        """The PNG of ``arr`` (written once per ``key``: the source object, kept alive
        by the scene, so ids cannot be reused)."""
        key = id(arr if key is None else key)
        if key not in written:
            name = f"{stem}_{len(written)}.png"
            img = arr if arr.ndim == 2 else arr[..., :3][..., ::-1]
            cv2.imwrite(str(folder / name), np.ascontiguousarray(img))
            written[key] = name
        return written[key]

    traced = traced_meshes(scene.meshes)
    for k, m in enumerate(traced):
        key = f"m{k}"
        arrays[f"{key}_v"], arrays[f"{key}_f"] = m.vertices, m.faces
        arrays[f"{key}_n"], arrays[f"{key}_uv"] = m.normals, m.uvs
        mat = m.material
        maps = {}
        for name, arr in (
            ("base", mat.base_color_map),
            ("normal", mat.normal_map),
            ("mr", mat.metallic_roughness_map),
        ):
            if arr is not None:
                maps[name] = image(arr, name)
        damage = image(m.damage_map, "damage") if m.damage_map is not None else None
        cut = bool(m.cut and damage)
        # a cut mesh's holes follow its spall field below a texel, as in the raster passes
        field = None
        if cut and m.spall_field is not None:
            f = m.spall_field
            field = {"map": image(f, "spall"), "size": [int(f.shape[1]), int(f.shape[0])]}
        crack = None
        if m.crack_map is not None:  # RG offsets and B width factor in the PNG's RGB
            rgb = m.crack_map.offsets
            crack = {
                "map": image(rgb, "crack", key=m.crack_map),
                "size": [int(rgb.shape[1]), int(rgb.shape[0])],
                "half_width": float(m.crack_map.half_width),
                "range": float(m.crack_map.range),
            }
        specs.append(
            {
                "key": key,
                "name": m.name,
                "material_key": "-".join(
                    str(x)
                    for x in (
                        id(mat),
                        damage,
                        cut,
                        m.inside_spall,
                        crack and crack["map"],
                        field and field["map"],
                        m.room is not None,
                    )
                ),
                "material": {
                    "name": mat.name,
                    "base_color": list(mat.base_color),
                    "roughness": float(mat.roughness),
                    "metallic": float(mat.metallic),
                    "maps": maps,
                    "damage": damage,
                    "cut": cut,
                    "spall_field": field,
                    "inside_spall": bool(m.inside_spall),
                    "crack": crack,
                    # a pane with a room behind it lets light through (rastergen.render.windows)
                    "glass": GLASS_TRANSMISSION if m.room is not None else 0.0,
                    "alpha": float(mat.base_color[3]),
                    # the rooms behind the panes (after the scene's own meshes)
                    "one_sided": k >= len(scene.meshes),
                },
                "rg_class": m.component_class,
                "rg_instance": m.instance_id,
                "rg_state": m.damage_state,
                "rg_scene": m.scene_class,
                "casts_shadow": m.casts_shadow,
            }
        )
    # allow_pickle: the default, given so that numpy's type hints do not match **arrays to it
    np.savez(folder / "meshes.npz", allow_pickle=True, **arrays)
    info = {"meshes": specs, **export_light(scene, folder), "constants": worker_constants()}
    (folder / "scene.json").write_text(json.dumps(info))


def export_light(scene: Scene, folder: Path) -> dict:
    """Write the sky of ``scene`` as a Radiance HDR environment image into ``folder``
    and ``light.json`` (its name, the sun's direction and irradiance); returns the
    latter's content."""
    name = f"sky_{len(list(folder.glob('sky_*.hdr')))}.hdr"  # a new name: Blender caches
    sky = _sky_image(scene)
    cv2.imwrite(str(folder / name), np.ascontiguousarray(sky[..., ::-1]))
    info = {
        "sky": name,
        "sun_direction": [float(x) for x in scene.sun.unit()],
        "sun_radiance": [float(x) for x in scene.sun.radiance],
    }
    (folder / "light.json").write_text(json.dumps(info))
    return info


class CyclesRenderer:
    """The ``cycles`` backend (see the module docstring). ``samples`` per pixel of the
    image, ``denoise`` with OpenImageDenoise; labels always one centred sample."""

    backend = "cycles"
    supported_passes = frozenset(PASSES)

    def __init__(
        self,
        samples: int = 16,
        denoise: bool = False,
        tile_size: int = 2048,
        python: str | None = None,
    ):
        if samples < 1:
            raise RenderError(f"samples: {samples}; allowed: >= 1")
        self.samples, self.denoise, self.tile_size = samples, denoise, tile_size
        exe = python or blender_python()
        if exe is None:
            raise EnvironmentProblem(INSTALL_HINT)
        self._dir = Path(tempfile.mkdtemp(prefix="rastergen_cycles_"))
        self._proc: subprocess.Popen[str] | None = subprocess.Popen(
            [exe, str(_WORKER)],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            text=True,
        )
        self._meshes: tuple[SceneMesh, ...] | None = None
        self._light: tuple[Sun, Sky] | None = None

    def _ask(self, cmd: dict) -> dict:
        if self._proc is None:
            raise RenderError("this renderer has been closed")
        stdin, stdout = self._proc.stdin, self._proc.stdout
        assert stdin is not None and stdout is not None  # both opened as pipes
        stdin.write(json.dumps(cmd) + "\n")
        stdin.flush()
        line = stdout.readline()
        if not line:
            raise EnvironmentProblem(f"the Cycles worker exited ({INSTALL_HINT})")
        reply = json.loads(line)
        if not reply.get("ok"):
            raise RenderError(f"Cycles worker: {reply.get('error')}\n{reply.get('trace', '')}")
        return reply

    def close(self) -> None:
        if self._proc is not None:
            with contextlib.suppress(RenderError, EnvironmentProblem, BrokenPipeError):
                self._ask({"cmd": "quit"})
            self._proc.wait(timeout=30)
            self._proc = None
        shutil.rmtree(self._dir, ignore_errors=True)

    def __enter__(self) -> CyclesRenderer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def prepare(self, scene: Scene) -> None:
        """Translate ``scene`` for Blender now, not at its first frame.

        The meshes are translated once per meshes tuple; a scene with the same meshes
        under another sun or sky (the next survey: ``Scene(meshes, sun, sky)``) only
        replaces the worker's sky and sun, as the raster backend keeps its upload and
        redraws its shadow map."""
        folder = self._dir / "scene"
        if self._meshes is not scene.meshes:  # translate a scene once
            shutil.rmtree(folder, ignore_errors=True)
            folder.mkdir()
            export_scene(scene, folder)
            self._ask({"cmd": "scene", "dir": str(folder)})
            self._meshes, self._light = scene.meshes, (scene.sun, scene.sky)
        elif self._light != (scene.sun, scene.sky):
            export_light(scene, folder)
            self._ask({"cmd": "light", "dir": str(folder)})
            self._light = (scene.sun, scene.sky)

    def render(self, scene: Scene, camera: Camera, passes=PASSES) -> Frame:
        passes = check_passes(passes, self.supported_passes)
        if camera.distorted:
            raise RenderError("the Cycles backend renders ideal pinhole cameras only")
        self.prepare(scene)
        out = self._dir / "frame.npz"
        cam = {
            "width": camera.width,
            "height": camera.height,
            "K": camera.K.tolist(),
            "R": camera.R.tolist(),
            "center": camera.center.tolist(),
            "near": camera.near,
            "far": camera.far,
        }
        labels = any(p != "rgb" for p in passes)
        self._ask(
            {
                "cmd": "render",
                "camera": cam,
                "out": str(out),
                "samples": self.samples,
                "denoise": self.denoise,
                "tile_size": self.tile_size,
                "labels": labels,
            }
        )
        with np.load(out) as data:
            arrays = self._arrays(dict(data), camera, scene)
        linear = np.asarray(arrays["radiance"], np.float32)
        passed = {p: arrays[p] for p in passes}
        return Frame(camera, passed, self.backend, self.supported_passes, radiance=linear)

    def _arrays(self, data: dict, camera: Camera, scene: Scene) -> dict:
        out = {"rgb": _tonemap(data["radiance"], scene.exposure), "radiance": data["radiance"]}
        if "rg_hit" not in data:
            return out
        hit = data["rg_hit"] > 0.5

        def ids(name: str, dtype) -> np.ndarray:
            return np.where(hit, np.round(data[name]), 0).astype(dtype)

        out["component_class"] = ids("rg_class", np.uint8)
        out["component"] = np.take(PAPER_COMPONENT_LUT, out["component_class"])
        out["instance"] = ids("rg_instance", np.uint16)
        out["damage_state"] = ids("rg_state", np.uint8)
        out["damage"] = ids("rg_damage", np.uint8)
        out["scene"] = ids("rg_scene", np.uint8)
        pos = data["rg_position"].astype(np.float64)
        z = pos @ camera.R[2] + camera.t[2]
        out["depth"] = np.where(hit, z, 0).astype(np.float32)
        n = data["rg_normal"].astype(np.float32)
        norm = np.linalg.norm(n, axis=-1, keepdims=True)
        out["normals"] = np.where(hit[..., None], n / np.maximum(norm, 1e-12), 0).astype(np.float32)
        return out
