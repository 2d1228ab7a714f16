"""Windows in the raster backend: rooms behind the glass and the block mirrored in it.

A window pane (``SceneMesh.room``) is drawn by the ``WINDOW`` variant of ``pbr.glsl``
(``shaders/common/window.glsl``):

* **Rooms** by interior mapping (van Dongen 2008). Each pane vertex carries its point in
  the wall panel it sits in and the panel's size (``rastergen.render.upload``), so the
  room behind it is the box behind that panel: the bay between the columns and the
  story between the slabs, with a depth drawn per window in ``ROOM_DEPTH``. The view
  ray is followed into the box; it shows the back wall (a door or a picture on it), the
  floor (planks, tiles or carpet), the ceiling or a side wall, each darker away from the
  window and into its corners; a furniture card (a low piece or a tall one) and a layer
  just behind the glass (side curtains, a blind let down part way, a net curtain).
  Every choice is an integer hash of the pane's instance id: a window looks the same
  from every camera and in every run. The rooms are lit by the sky on the facade.
* **Reflections** from an environment map of the block: the scene without the inspected
  building, rendered once per scene and sun from the building's centre into six
  90-degree faces (``ENV_FACES``, ``ENV_SIZE`` square each, linear radiance) with the
  same programs as the image (sun, shadows, sky). A reflected ray is intersected with
  the street space around the building (``street_box``: out to the nearest neighbour
  facade on each side, the ground below; box projection, Lagarde and Zanuttini 2012),
  and the direction from the capture point to that hit reads the map, so the facade
  across the street appears where it stands rather than at infinity.

Labels never see any of this: the label pass draws a pane as a pane. The Cycles
backend draws glass over the building's real interior (its slabs and the back of its
walls); ``docs/rendering.md`` says where the two differ.
"""

from __future__ import annotations

import numpy as np

from rastergen.cameras.pinhole import Camera
from rastergen.core.scene import SceneMesh
from rastergen.labels import SceneClass

#: the rooms' depth behind the glass, metres (drawn per window between the two)
ROOM_DEPTH = (3.0, 6.0)
#: side of one face of the environment map, texels
ENV_SIZE = 128
#: per face: the camera's forward axis and its image's down axis (window.glsl's
#: ENV_FORWARD and ENV_DOWN); right = down x forward. Laid out 3 x 2, face k at column
#: k % 3, row k // 3.
ENV_FACES = (
    ((1, 0, 0), (0, 0, -1)),
    ((-1, 0, 0), (0, 0, -1)),
    ((0, 1, 0), (0, 0, -1)),
    ((0, -1, 0), (0, 0, -1)),
    ((0, 0, 1), (0, 1, 0)),
    ((0, 0, -1), (0, -1, 0)),
)
#: how far the street space reaches from a facade without a neighbour across it, metres
OPEN_REACH = 30.0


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


def atlas(faces: list[np.ndarray]) -> np.ndarray:
    """The six (N, N, 3) face images (image order, row 0 at the top) as one (2 N, 3 N, 3)
    float32 image, face k at column k % 3, row k // 3; uploaded as it is, its row 0 is
    the texture's v = 0, as window.glsl reads it."""
    n = faces[0].shape[0]
    out = np.zeros((2 * n, 3 * n, 3), np.float32)
    for k, face in enumerate(faces):
        r, c = divmod(k, 3)
        out[r * n : (r + 1) * n, c * n : (c + 1) * n] = face
    return out


def street_box(
    meshes: tuple[SceneMesh, ...], building: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(capture point, proxy box low corner, high corner) around the ``building`` bounds
    (2, 3): on each side out to the nearest neighbour facade that faces it (a
    neighbour's bounds beyond that side, overlapping the building along it), or
    ``OPEN_REACH`` without one; from the ground to the tallest of them."""
    lo, hi = building[0].astype(float), building[1].astype(float)
    box_lo = np.array([lo[0] - OPEN_REACH, lo[1] - OPEN_REACH, min(0.0, lo[2])])
    box_hi = np.array([hi[0] + OPEN_REACH, hi[1] + OPEN_REACH, hi[2]])
    for m in meshes:
        if m.scene_class != SceneClass.NEIGHBOUR:
            continue
        b0, b1 = m.bounds()
        box_hi[2] = max(box_hi[2], float(b1[2]))
        for axis in (0, 1):
            other = 1 - axis
            if b1[other] <= lo[other] or b0[other] >= hi[other]:
                continue  # not across from this building along that side
            if b0[axis] >= hi[axis]:
                box_hi[axis] = min(box_hi[axis], float(b0[axis]))
            elif b1[axis] <= lo[axis]:
                box_lo[axis] = max(box_lo[axis], float(b1[axis]))
    centre = np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, (lo[2] + hi[2]) / 2])
    box_hi[2] = max(box_hi[2], centre[2] + 1.0)
    return centre, box_lo, box_hi
