"""Windows in the raster backend: rooms behind the glass and the block mirrored in it.

A window pane (``SceneMesh.room``) is drawn by the ``WINDOW`` variant of ``pbr.glsl``
(``shaders/common/window.glsl``):

* **Rooms** by interior mapping (van Dongen 2008). Each pane vertex carries its point in
  the wall panel it sits in, the panel's size, the room's depth and its cell
  (``rastergen.render.upload``): the room behind a pane is the cell of the structural
  grid it opens into (between the columns beside it and the slabs below and above, back
  to the next column line; ``rastergen.geometry.scene_mesh.window_rooms``), so a corner
  room shows through both of its windows. The view ray is followed into the box; it
  shows the back wall (a door or a picture on it), the floor (planks, tiles or carpet),
  the ceiling or a side wall, each darker away from the window and into its corners; a
  furniture card (a low piece or a tall one) and a layer just behind the glass (side
  curtains, a blind let down part way, a net curtain). The finishes are an integer
  hash of the cell's id, what stands at a window a hash of the pane's instance id: a
  room looks the same from every camera, through each of its windows, in every run.
  The rooms are lit by the sky and sun on the facade.
* **Reflections** from an environment map of the block: the scene without the inspected
  building, rendered once per scene and sun from the building's centre into six
  90-degree faces (``ENV_FACES``, ``ENV_SIZE`` square each, linear radiance) with the
  same programs as the image (sun, shadows, sky), each texel also holding how far from
  the capture point the surface it shows lies (``ENV_SKY`` where it shows the sky). A
  mirrored ray is followed from the glass through that map as through a distance
  impostor (Szirmay-Kalos et al. 2005): ``ENV_MARCH_STEPS`` points along it, evenly
  spaced along the chord their directions from the capture point draw on the map (out
  to ``ENV_MARCH_REACH`` times the glass's distance from the capture point), are looked
  up until one lies beyond the surface the map shows in its direction; two secant steps
  find the crossing, whose texel is what the glass mirrors. A ray that crosses nothing
  sees what the map shows along it where that lies farther, else the sky (upward) or
  the map's far ground (downward). So the facade across the street sits where it stands,
  and a ray that passes over its roof sees the sky behind it, as a traced ray does.

Labels never see any of this: the label pass draws a pane as a pane. The Cycles backend
gets the same rooms as real surfaces behind clear glass (``cell_meshes``,
``room_meshes``: the same hashes in Python) and traces the daylight that comes in
through the windows.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from rastergen.cameras.pinhole import Camera
from rastergen.constants import CURTAIN_DEPTH, NET_COVER
from rastergen.core.scene import Material, SceneMesh

#: side of one face of the environment map, texels
ENV_SIZE = 256
#: per face: the camera's forward axis and its image's down axis; right = down x
#: forward. The faces go to the GL as the cube map faces of the same axes, in the same
#: order (+x, -x, +y, -y, +z, -z: ``cube_faces``).
ENV_FACES = (
    ((1, 0, 0), (0, 0, -1)),
    ((-1, 0, 0), (0, 0, -1)),
    ((0, 1, 0), (0, 0, -1)),
    ((0, -1, 0), (0, 0, -1)),
    ((0, 0, 1), (0, 1, 0)),
    ((0, 0, -1), (0, -1, 0)),
)
#: the distance an environment map's texel holds where it shows the sky, metres (beyond
#: any march: no mirrored ray crosses it)
ENV_SKY = 1.0e4


def face_cameras(centre: np.ndarray, size: int = ENV_SIZE) -> list[Camera]:
    """The six 90-degree cameras of the environment map at ``centre``, in ``ENV_FACES``
    order: pixel centres at integers, so the face's edge is at -0.5 and size - 0.5."""
    f = size / 2.0
    K = np.array([[f, 0.0, f - 0.5], [0.0, f, f - 0.5], [0.0, 0.0, 1.0]])
    cams = []
    for forward, down in ENV_FACES:
        fw, dn = np.asarray(forward, float), np.asarray(down, float)
        R = np.stack([np.cross(dn, fw), dn, fw])
        cams.append(Camera(K, size, size, R, -R @ centre, near=0.05, far=2000.0))
    return cams


#: the ambient cube's axes, in the order of ``block_light``'s rows
CUBE_AXES = ((1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1))


#: below this cover (a share of a cosine-weighted hemisphere) an axis of
#: ``block_light`` takes the mean over every axis: what little stands there says little
BLOCK_COVER_MIN = 0.01


def block_light(
    faces: list[np.ndarray], standing: list[np.ndarray], cams: list[Camera]
) -> np.ndarray | None:
    """(6, 3) float32: the mean radiance, cosine-weighted, of what the six faces of an
    environment map (``face_cameras``' images, linear radiance) show where something
    stands (``standing``: drawn, and not ground), over the hemisphere around each of
    ``CUBE_AXES``: an ambient cube (Mitchell et al. 2006) of the ratio of its irradiance
    to its cover. An axis whose hemisphere is less than ``BLOCK_COVER_MIN`` covered
    takes the mean over all of them; None where nothing stands at all. The shader
    blends a normal's three axes by its squared components: the light the image
    pass's BOUNCE variant gives the occluded share of a texel's hemisphere (the AO
    bake's occluders are what stands, not the ground). Unlike low-order spherical
    harmonics an ambient cube never rings: a direction where nothing stands has no
    cover."""
    axes = np.asarray(CUBE_AXES, np.float64)
    light, cover = np.zeros((6, 3)), np.zeros(6)
    for face, mask, cam in zip(faces, standing, cams, strict=True):
        n = face.shape[0]
        f, c = cam.K[0, 0], cam.K[0, 2]
        u, v = np.meshgrid(np.arange(n, dtype=np.float64), np.arange(n, dtype=np.float64))
        ray = np.stack([(u - c) / f, (v - c) / f, np.ones_like(u)], -1)
        length = np.linalg.norm(ray, axis=-1)
        d = (ray / length[..., None]) @ cam.R  # world directions (R: camera axes)
        w = (mask / (f * f * length**3))[..., None] * np.maximum(d @ axes.T, 0.0)  # (n, n, 6)
        light += np.einsum("ijk,ijc->kc", w, face.astype(np.float64))
        cover += w.sum((0, 1))
    if cover.sum() <= 0:
        return None
    mean = light.sum(0) / cover.sum()
    low = cover < BLOCK_COVER_MIN * np.pi
    out = np.where(low[:, None], mean, light / np.maximum(cover, 1e-12)[:, None])
    return out.astype(np.float32)


def _cube_directions(n: int) -> list[np.ndarray]:
    """Per GL cube map face (+x, -x, +y, -y, +z, -z), the (N, N, 3) direction through
    each texel's centre, [row from t = 0, column from s = 0]: the GL's own face
    conventions (the OpenGL 4.5 specification, table 8.19), major axis at 1."""
    c = (np.arange(n) + 0.5) / n * 2.0 - 1.0
    sc, tc = np.meshgrid(c, c)  # [row j, column i]: tc by the row, sc by the column
    one = np.ones_like(sc)
    axes = (
        (one, -tc, -sc),
        (-one, -tc, sc),
        (sc, one, tc),
        (sc, -one, -tc),
        (sc, -tc, one),
        (-sc, -tc, -one),
    )
    return [np.stack(a, -1) for a in axes]


def cube_faces(faces: list[np.ndarray]) -> list[np.ndarray]:
    """The six (N, N, C) images of ``face_cameras`` (``ENV_FACES`` order, image row 0 at
    the top) as the GL's cube map faces of the same axes, each as the GL takes its data
    (row 0 at t = 0): every texel is the one that the face camera shows in the direction
    the GL looks it up in (both grids have their texel centres at the same directions),
    so a ``samplerCube`` lookup along d sees what the map's camera saw along d."""
    n = faces[0].shape[0]
    out = []
    for (forward, down), d, face in zip(ENV_FACES, _cube_directions(n), faces, strict=True):
        fw, dn = np.asarray(forward, float), np.asarray(down, float)
        z = d @ fw
        x = np.rint((d @ np.cross(dn, fw)) / z * (n / 2) + n / 2 - 0.5).astype(np.intp)
        y = np.rint((d @ dn) / z * (n / 2) + n / 2 - 0.5).astype(np.intp)
        out.append(np.ascontiguousarray(face[y, x], np.float32))
    return out


def capture_point(building: np.ndarray) -> np.ndarray:
    """Where the environment map is captured: the centre of the ``building`` bounds
    (2, 3), the point every facade's windows are nearest to on the whole."""
    return (building[0].astype(float) + building[1].astype(float)) / 2.0


# -- the rooms as geometry, for the Cycles backend ---------------------------------------
# window.glsl draws each room from integer hashes of its cell's id and its pane's id;
# these are the same choices in Python (window_hash, window_random: the same uint32
# arithmetic), so that the path tracer finds the same room behind the same pane as real
# surfaces: per cell a box (floor, ceiling, the sides inside the building) in the cell's
# finishes, per pane the back wall's door or picture, the furniture card and the curtain
# layer (the procedural detail of the raster finishes, planks, tiles and folds, is left
# out). The light that reaches them comes in through the windows.
_M32 = 0xFFFFFFFF
_WALLS = ((0.62, 0.58, 0.50), (0.50, 0.52, 0.52), (0.56, 0.45, 0.34))
_FLOORS = ((0.26, 0.14, 0.07), (0.32, 0.31, 0.29), (0.20, 0.16, 0.15))
_WOODS = ((0.18, 0.10, 0.05), (0.45, 0.40, 0.33), (0.12, 0.14, 0.18))
_CLOTHS = ((0.55, 0.50, 0.42), (0.40, 0.12, 0.10), (0.25, 0.30, 0.42))
CEILING = (0.70, 0.70, 0.70)
DOOR = (0.22, 0.13, 0.07)
BLIND = (0.62, 0.60, 0.55)
NET = (0.75, 0.75, 0.75)
#: window.glsl's multiplier from a cell id to its finishes' seed
_CELL_SEED = 0x632BE5AB


def window_hash(x: int) -> int:
    """window.glsl's ``window_hash`` (Wellons' lowbias32) on a uint32."""
    x &= _M32
    x ^= x >> 16
    x = (x * 0x7FEB352D) & _M32
    x ^= x >> 15
    x = (x * 0x846CA68B) & _M32
    x ^= x >> 16
    return x


def window_random(seed: int, k: int) -> float:
    """window.glsl's ``window_random``: the k-th number in [0, 1) of a window."""
    x = (seed * 0x9E3779B9 + k * 0x85EBCA6B + 0x165667B1) & _M32
    return (window_hash(x) >> 8) / 16777216.0


def _pick3(r: float, options):
    return options[0] if r < 0.333 else (options[1] if r < 0.667 else options[2])


def _mix(a: float, b: float, t: float) -> float:
    return a + (b - a) * t


def cell_finishes(cell: int) -> tuple[tuple, tuple]:
    """(wall colour, floor colour) of grid cell ``cell``, linear albedo."""
    seed = (cell * _CELL_SEED) & _M32
    return _pick3(window_random(seed, 1), _WALLS), _pick3(window_random(seed, 2), _FLOORS)


def pane_parts(seed: int, width: float, height: float, depth: float) -> list[tuple]:
    """What stands at window ``seed`` (a pane's instance id) as window.glsl draws it:
    ``(name, colour, (x0, y0, x1, y1, distance from the glass))`` in room coordinates."""
    r = [window_random(seed, k) for k in range(19)]
    w, h = width, height
    parts: list[tuple] = []
    dx = r[3] * max(w - 1.0, 0.0)
    if r[4] < 0.35:
        parts.append(("door", DOOR, (dx, 0.0, min(dx + 0.9, w), min(2.05, h), depth - 0.01)))
    elif r[4] > 0.6:
        colour = (0.15 + 0.5 * r[5], 0.2, 0.3)
        parts.append(("picture", colour, (dx, 1.2, min(dx + 0.8, w), 1.75, depth - 0.01)))
    if r[8] < 0.75:
        zf = depth * _mix(0.5, 0.8, r[7])
        f0 = r[9] * w * 0.6
        f1 = f0 + w * _mix(0.25, 0.5, r[10])
        fh = _mix(1.7, 2.1, r[12]) if r[11] < 0.4 else _mix(0.7, 0.95, r[12])
        parts.append(("furniture", _pick3(r[13], _WOODS), (f0, 0.0, min(f1, w), fh, zf)))
    c = CURTAIN_DEPTH
    if r[14] < 0.35:
        cloth = _pick3(r[15], _CLOTHS)
        cl, cr = w * _mix(0.08, 0.3, r[16]), w * _mix(0.08, 0.3, r[17])
        parts.append(("curtain_left", cloth, (0.0, 0.0, cl, h, c)))
        parts.append(("curtain_right", cloth, (w - cr, 0.0, w, h, c)))
    elif r[14] < 0.6:
        parts.append(("blind", BLIND, (0.0, h * _mix(0.35, 1.0, r[18]), w, h, c)))
    elif r[14] < 0.75:
        parts.append(("net", NET, (0.0, 0.0, w, h, c)))
    return parts


def _frame(pane: SceneMesh) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """(origin, along, inward, the glass's distance from the origin) of a pane's room."""
    room = pane.room
    assert room is not None
    along = np.asarray(room.along, float)
    inward = np.cross((0.0, 0.0, 1.0), along)
    origin = np.asarray(room.origin, float)
    glass = float(((pane.vertices - origin) @ inward).mean())
    return origin, along, inward, glass


def _quad(pane: SceneMesh, name: str, corners, normal, colour, alpha=1.0) -> SceneMesh:
    """A rectangle facing ``normal``, in ``colour``, labelled as ``pane`` (a camera sees
    it only through the glass)."""
    v = np.array(corners, np.float32)
    f = np.array([[0, 1, 2], [0, 2, 3]], np.uint32)  # counter-clockwise seen from the normal
    if np.dot(np.cross(v[1] - v[0], v[2] - v[0]), normal) < 0:
        f = np.ascontiguousarray(f[:, ::-1])
    return replace(
        pane,
        name=f"{pane.name}/room/{name}",
        vertices=v,
        normals=np.tile(np.asarray(normal, np.float32), (4, 1)),
        uvs=np.zeros((4, 2), np.float32),
        faces=f,
        material=Material(f"room_{name}", (*colour, alpha), 0.9),
        damage_map=None,
        crack_map=None,
        room=None,
    )


def room_meshes(pane: SceneMesh) -> list[SceneMesh]:
    """What stands at ``pane`` (which has a ``room``) as surfaces, for a backend that
    traces light (Cycles): its back wall's door or picture, its furniture card and its
    curtain layer, facing the window (``cell_meshes`` makes the room itself)."""
    room = pane.room
    assert room is not None
    origin, along, inward, glass = _frame(pane)
    up = np.array([0.0, 0.0, 1.0])

    def at(x, y, d):
        return origin + x * along + y * up + (glass + d) * inward

    out = []
    for name, colour, (x0, y0, x1, y1, d) in pane_parts(
        pane.instance_id, room.width, room.height, room.depth
    ):
        corners = [at(x0, y0, d), at(x1, y0, d), at(x1, y1, d), at(x0, y1, d)]
        alpha = NET_COVER if name == "net" else 1.0
        out.append(_quad(pane, name, corners, -inward, colour, alpha))
    return out


def cell_meshes(panes: list[SceneMesh], building: np.ndarray) -> list[SceneMesh]:
    """The room of the grid cell that ``panes`` (each with a ``room`` of one ``cell``)
    open into, for Cycles: the box every pane's room spans (the intersection of their
    boxes: each reaches from its glass to the column faces across), its floor, ceiling
    and the sides that lie inside the ``building`` bounds (2, 3), facing in, in the
    cell's finishes. The sides on a facade are left open: the facade's walls and its
    windows close them."""
    lo, hi = np.full(3, -np.inf), np.full(3, np.inf)
    for pane in panes:
        room = pane.room
        assert room is not None
        origin, along, inward, glass = _frame(pane)
        up = np.array([0.0, 0.0, 1.0])
        pts = np.array(
            [
                origin + x * along + y * up + (glass + d) * inward
                for x in (0.0, room.width)
                for y in (0.0, room.height)
                for d in (0.0, room.depth)
            ]
        )
        lo, hi = np.maximum(lo, pts.min(0)), np.minimum(hi, pts.max(0))
    first = panes[0]
    assert first.room is not None
    wall, floor = cell_finishes(first.room.cell)
    x0, y0, z0 = lo
    x1, y1, z1 = hi
    faces = [
        ("floor", [(x0, y0, z0), (x1, y0, z0), (x1, y1, z0), (x0, y1, z0)], (0, 0, 1), floor),
        ("ceiling", [(x0, y0, z1), (x1, y0, z1), (x1, y1, z1), (x0, y1, z1)], (0, 0, -1), CEILING),
    ]
    inner = 1.0  # a side this far inside the building's bounds is not on a facade
    if x0 > building[0][0] + inner:
        faces.append(
            ("west", [(x0, y0, z0), (x0, y1, z0), (x0, y1, z1), (x0, y0, z1)], (1, 0, 0), wall)
        )
    if x1 < building[1][0] - inner:
        faces.append(
            ("east", [(x1, y0, z0), (x1, y1, z0), (x1, y1, z1), (x1, y0, z1)], (-1, 0, 0), wall)
        )
    if y0 > building[0][1] + inner:
        faces.append(
            ("south", [(x0, y0, z0), (x1, y0, z0), (x1, y0, z1), (x0, y0, z1)], (0, 1, 0), wall)
        )
    if y1 < building[1][1] - inner:
        faces.append(
            ("north", [(x0, y1, z0), (x1, y1, z0), (x1, y1, z1), (x0, y1, z1)], (0, -1, 0), wall)
        )
    # a hair inside the box: never coplanar with the slabs and walls that bound it
    shrink = np.array([0.002, 0.002, 0.002])
    centre = (lo + hi) / 2
    out = []
    for name, corners, normal, colour in faces:
        c = np.asarray(corners, float)
        c = c + np.sign(centre - c) * shrink
        out.append(_quad(first, f"cell_{name}", c, np.asarray(normal, float), colour))
    return out
