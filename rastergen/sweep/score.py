"""Scoring views against the building's surface samples (``rastergen.sweep.surface``).

A view is rendered at the scoring size by an occlusion pass (``rastergen.render.
occlusion``: depth and instance of every mesh of the scene in one draw call, RGB off)
that shows what the raster backend's exact label pass shows, except that spall reliefs
(nine tenths of a damaged building's triangles, and so of a frame's vertex work) are
left out and the holes they sit in are drawn closed: a relief sample (spall or exposed
rebar) then counts as seen where its component's surface in front of it is, within
``RELIEF_DEPTH_M`` (the rim of a spall hiding its own floor at grazing angles is not
modelled). A surface sample is *seen* by a view when it projects inside the image,
faces the camera and nothing is in front of it at the pixel whose centre is nearest
its projection: that pixel shows nothing, or shows the sample's own component at a
depth not nearer than the sample's less ``DEPTH_TOL_M`` plus the depth change across a
pixel of its surface at its incidence, or shows another surface no nearer than the
sample's depth less ``EDGE_TOL_M`` plus that change capped at 45 degrees (a coplanar
neighbour, or the background at an edge; so a sample within a pixel of another
component seen at a grazing angle may count as hidden: coverage errs low). Lens
distortion is left out of scoring (the ideal pinhole's pixels).

At a seen sample, for the camera's full image (not the scoring size):

- GSD (mm/px): the longer side of one pixel's footprint on the sample's surface, the
  inverse of the smallest singular value of the Jacobian from the surface's tangent
  plane to the image. A camera facing a wall at distance D with focal length f px has
  D/f everywhere on it; tilted so that its axis meets the wall at incidence t, D/(f cos t)
  where the axis meets it.
- incidence: the angle between the surface normal and the direction to the camera.
- pixels across a crack: the crack's width in mm over the GSD (a lower bound: the
  footprint's longer side).

``PlanAccumulator`` keeps, per sample, the views that saw it, those at the target
(GSD <= target, incidence <= limit) and the finest GSD; per crack sample the most
pixels across. ``mark_exterior`` tells the inspectable surface with the renderer's exact
label pass of the building alone (``only_scene_class``): the samples seen from far
cameras in ``EXTERIOR_DIRECTIONS`` around and above it (never from below: a building
drawn alone is open at its base) and from cameras 1.5 m above the ground around it
looking up (``EXTERIOR_GROUND_AZIMUTHS``: balcony soffits and overhangs), at incidence
under 80 degrees, where the pixel shows the sample's own face (``strict``: same
component, normals within 25 degrees; so a face hidden a few mm behind another, as
where a wall abuts a column or under a slab, is not inspectable, whatever the pixel
size).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from rastergen.cameras.pinhole import Camera, look_at
from rastergen.labels import SceneClass
from rastergen.render.frame import NothingInView
from rastergen.render.occlusion import OcclusionPass
from rastergen.scene import Scene
from rastergen.sweep.surface import Surface, facade_of

DEPTH_TOL_M = 0.02
EDGE_TOL_M = 0.005
STRICT_NORMAL_DOT = 0.9
RELIEF_DEPTH_M = 0.15
OVERLAP_TOL_M = 0.1
EXTERIOR_INCIDENCE_DEG = 80.0
#: (azimuth, elevation) degrees of the far cameras that tell the exterior
EXTERIOR_DIRECTIONS = (
    *((float(a), float(e)) for e in (0.0, 15.0, 40.0, 65.0) for a in range(0, 360, 30)),
    (0.0, 89.0),
)
#: azimuths (degrees) of the near-ground cameras that look up at the building's soffits
EXTERIOR_GROUND_AZIMUTHS = tuple(float(a) for a in range(0, 360, 20))


def scoring_camera(camera: Camera, width: int) -> Camera:
    """``camera`` (without distortion) at ``width`` pixels across, same field of view."""
    s = width / camera.width
    height = max(1, round(camera.height * s))
    K = camera.K.copy()
    K[0, 0] *= s
    K[1, 1] *= height / camera.height
    K[0, 1] *= s
    K[0, 2] = (K[0, 2] + 0.5) * s - 0.5
    K[1, 2] = (K[1, 2] + 0.5) * height / camera.height - 0.5
    return Camera(K, width, height, camera.R, camera.t, camera.near, camera.far, name=camera.name)


def _tangents(normals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    a = np.where(np.abs(normals[:, 2:3]) < 0.9, [[0.0, 0.0, 1.0]], [[1.0, 0.0, 0.0]])
    t1 = np.cross(normals, a)
    t1 /= np.linalg.norm(t1, axis=1, keepdims=True)
    return t1, np.cross(normals, t1)


def gsd_mm(
    camera: Camera,
    points: np.ndarray,
    normals: np.ndarray,
    tangents: tuple[np.ndarray, np.ndarray] | None = None,
) -> np.ndarray:
    """(N,) GSD in mm/px of ``camera``'s image at surface points with unit normals (module
    docstring); inf where the point is behind the camera or seen edge-on. ``tangents``:
    two unit vectors across each normal (made from the normals when not given)."""
    X = points @ camera.R.T + camera.t
    Z = X[:, 2]
    ok = Z > 1e-9
    Zs = np.where(ok, Z, 1.0)
    fx, fy, skew = camera.K[0, 0], camera.K[1, 1], camera.K[0, 1]
    t1, t2 = _tangents(normals) if tangents is None else tangents
    cols = []
    for t in (t1, t2):
        d = t @ camera.R.T  # tangent in camera axes
        du = (fx * d[:, 0] + skew * d[:, 1]) / Zs - (fx * X[:, 0] + skew * X[:, 1]) * d[
            :, 2
        ] / Zs**2
        dv = fy * d[:, 1] / Zs - fy * X[:, 1] * d[:, 2] / Zs**2
        cols.append((du, dv))
    (a, c), (b, d) = cols  # J = [[a, b], [c, d]] (pixels per metre)
    s = a * a + b * b + c * c + d * d
    det = a * d - b * c
    smin2 = 0.5 * (s - np.sqrt(np.maximum(s * s - 4 * det * det, 0.0)))
    with np.errstate(divide="ignore"):
        out = 1000.0 / np.sqrt(smin2)
    return np.where(ok & (smin2 > 0), out, np.inf)


def cos_incidence(camera: Camera, points: np.ndarray, normals: np.ndarray) -> np.ndarray:
    to_cam = camera.center - points
    dist = np.linalg.norm(to_cam, axis=1)
    return np.einsum("ij,ij->i", normals, to_cam) / np.maximum(dist, 1e-12)


@dataclass
class Seen:
    """What one view sees: indices of the seen samples and their GSD and cos(incidence),
    the seen crack samples and their pixels across, and the scoring depth image."""

    index: np.ndarray
    gsd_mm: np.ndarray
    cos_inc: np.ndarray
    crack_index: np.ndarray
    crack_px: np.ndarray
    depth: np.ndarray  # (h, w) float32 at the scoring size
    camera: Camera  # the scoring camera


class Culler:
    """Groups of samples (one component's samples facing one way) with their bounding
    spheres and, for flat groups, their plane: a view skips the groups outside its
    frustum or facing away from it before it looks at single samples."""

    def __init__(
        self,
        points: np.ndarray,
        normals: np.ndarray,
        instance: np.ndarray,
        slack: np.ndarray | None = None,
    ) -> None:
        key = _group_key(instance, facade_of(normals))
        order = np.argsort(key, kind="stable")
        self.order = order
        self.points = np.ascontiguousarray(points[order], np.float64)
        self.normals = np.ascontiguousarray(normals[order], np.float64)
        self.instance = np.ascontiguousarray(instance[order])
        # extra depth allowed behind the sample's own component (m): a relief sample lies
        # up to a spall's depth behind the closed surface the occlusion pass draws
        self.slack = np.zeros(len(order), np.float32) if slack is None else slack[order]
        # visibility works in float32 (mm at a km): half the memory traffic
        self.points32 = self.points.astype(np.float32)
        self.normals32 = self.normals.astype(np.float32)
        k = key[order]
        cut = np.nonzero(np.diff(k))[0] + 1
        self.starts = np.concatenate([[0], cut]).astype(np.int64)[: len(k)]
        self.ends = np.concatenate([cut, [len(k)]]).astype(np.int64)[: len(k)]
        n = len(self.starts)
        self.centre = np.zeros((n, 3))
        self.radius = np.zeros(n)
        self.plane = np.zeros((n, 3))  # the flat group's normal; 0 when not flat
        self.reach = np.zeros(n)  # max n . p over a flat group
        for g, (a, b) in enumerate(zip(self.starts, self.ends, strict=True)):
            p, nn = self.points[a:b], self.normals[a:b]
            lo, hi = p.min(axis=0), p.max(axis=0)
            self.centre[g] = (lo + hi) / 2
            self.radius[g] = np.linalg.norm(hi - lo) / 2 + 1e-6
            mean = nn.mean(axis=0)
            length = np.linalg.norm(mean)
            if length > 0 and (nn @ (mean / length)).min() > 0.9999:
                self.plane[g] = mean / length
                self.reach[g] = float((p @ self.plane[g]).max())

    def candidates(self, cam: Camera) -> np.ndarray:
        """Indices (into the sorted samples) of the groups ``cam`` may see."""
        C = cam.center
        facing = (self.plane @ C - self.reach > 0) | ~self.plane.any(axis=1)
        Xc = self.centre @ cam.R.T + cam.t
        fx, fy, cx, cy = cam.K[0, 0], cam.K[1, 1], cam.K[0, 2], cam.K[1, 2]
        planes = np.array(
            [
                [fx, 0, cx + 0.5],
                [-fx, 0, cam.width - 0.5 - cx],
                [0, fy, cy + 0.5],
                [0, -fy, cam.height - 0.5 - cy],
                [0, 0, 1.0],
            ]
        )
        planes /= np.linalg.norm(planes, axis=1, keepdims=True)
        dist = Xc @ planes.T
        dist[:, 4] -= cam.near
        inside = (dist >= -(self.radius[:, None] + 1e-6)).all(axis=1)
        inside &= Xc[:, 2] - self.radius < cam.far
        groups = np.nonzero(facing & inside)[0]
        if not len(groups):
            return np.zeros(0, np.int64)
        lengths = self.ends[groups] - self.starts[groups]
        offsets = np.repeat(self.starts[groups] - (np.cumsum(lengths) - lengths), lengths)
        return np.arange(int(lengths.sum())) + offsets

    def visible(
        self, cam: Camera, pass_: Labels, strict: bool = False
    ) -> tuple[np.ndarray, np.ndarray]:
        """(original indices of the samples ``cam`` (the scoring camera whose pass gave
        ``pass_``) sees, their cos(incidence)); ``strict``: see ``visible``."""
        cand = self.candidates(cam)
        pts, nrm, ins = self.points32[cand], self.normals32[cand], self.instance[cand]
        idx, c = visible(cam, pass_, pts, nrm, ins, strict, self.slack[cand])
        return self.order[cand[idx]], c


def visible(
    cam: Camera,
    pass_: Labels,
    points: np.ndarray,
    normals: np.ndarray,
    instance: np.ndarray,
    strict: bool = False,
    slack: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """(indices of the points of components ``instance`` that ``cam`` (the scoring camera
    whose label pass gave ``pass_``) sees, their cos(incidence)): module docstring;
    ``strict`` counts only points whose pixel shows their own component."""
    dt = points.dtype
    X = points @ cam.R.T.astype(dt) + cam.t.astype(dt)
    z = X[:, 2]
    K = cam.K.astype(dt)
    zs = np.where(z > 0, z, dt.type(1))
    u = (K[0, 0] * X[:, 0] + K[0, 1] * X[:, 1]) / zs + K[0, 2]
    v = K[1, 1] * X[:, 1] / zs + K[1, 2]
    px, py = np.floor(u + 0.5), np.floor(v + 0.5)  # the pixel whose centre is nearest
    inside = (z > cam.near) & (z < cam.far)
    inside &= (px >= 0) & (px < cam.width) & (py >= 0) & (py < cam.height)
    idx = np.nonzero(inside)[0]
    px, py, z = px[idx].astype(np.int64), py[idx].astype(np.int64), z[idx]
    to_cam = cam.center.astype(dt) - points[idx]
    c = np.einsum("ij,ij->i", normals[idx], to_cam) / np.sqrt(np.einsum("ij,ij->i", to_cam, to_cam))
    facing = c > 0.02
    idx, px, py, z, c = idx[facing], px[facing], py[facing], z[facing], c[facing]
    found = pass_.depth[py, px]
    same = pass_.instance[py, px] == instance[idx]
    tan = np.sqrt(np.maximum(1.0 - c * c, 0.0)) / c
    pixel = z / cam.K[0, 0]  # a pixel's size across the ray, m
    # own component: the pixel centre sees its surface up to a pixel's depth change away;
    # another: a surface nearer than a pixel at 45 degrees hides the sample
    own = DEPTH_TOL_M + pixel * (1.0 + np.minimum(tan, 20.0))
    if slack is not None:
        own = own + slack[idx]
    tol = np.where(same, own, EDGE_TOL_M + pixel * np.minimum(tan, 1.0))
    if strict:  # the pixel shows the sample's own face: same component, same facing
        assert pass_.normals is not None, "strict visibility needs the normals pass"
        same &= np.einsum("ij,ij->i", pass_.normals[py, px], normals[idx]) > STRICT_NORMAL_DOT
        ok = same & (found >= z - tol)
    else:
        ok = (found == 0) | (found >= z - tol)
    return idx[ok], c[ok]


@dataclass(frozen=True)
class Labels:
    """The scoring pass of one camera: depth (m; 0: nothing), instance ids and, when
    asked for, world normals."""

    depth: np.ndarray
    instance: np.ndarray
    normals: np.ndarray | None = None


def render_labels(
    renderer, scene: Scene, cam: Camera, only_scene_class: int = 0, normals: bool = False
) -> Labels:
    """The exact depth and instance (and ``normals``) passes of ``cam`` (zeros where it
    sees nothing)."""
    passes = ("depth", "instance", "normals") if normals else ("depth", "instance")
    try:
        f = renderer.render(scene, cam, passes, only_scene_class=only_scene_class)
    except NothingInView:
        zero = np.zeros((cam.height, cam.width), np.float32)
        n = np.zeros((cam.height, cam.width, 3), np.float32) if normals else None
        return Labels(zero, zero.astype(np.uint16), n)
    return Labels(f["depth"], f["instance"], f["normals"] if normals else None)


class Scorer:
    """Scores cameras against a surface with one long-lived occlusion pass."""

    def __init__(self, occlusion: OcclusionPass, surface: Surface, score_width: int) -> None:
        """``occlusion``: the scene's occluders (every mesh but the spall reliefs)."""
        self.occlusion, self.surface = occlusion, surface
        self.score_width = int(score_width)
        relief = np.zeros(len(surface), bool) if surface.relief is None else surface.relief
        slack = np.where(relief, RELIEF_DEPTH_M, 0.0).astype(np.float32)
        self.cull = Culler(surface.points, surface.normals, surface.instance, slack)
        self.crack_cull = Culler(
            surface.crack_points, surface.crack_normals, surface.crack_instance
        )
        self.tangents = _tangents(surface.normals)
        self.crack_tangents = _tangents(surface.crack_normals)

    def see(self, camera: Camera) -> Seen:
        """What ``camera`` sees of the surface (module docstring)."""
        s = self.surface
        cam = scoring_camera(camera, min(self.score_width, camera.width))
        labels = Labels(*self.occlusion.render(cam))
        idx, c = self.cull.visible(cam, labels)
        tan = (self.tangents[0][idx], self.tangents[1][idx])
        g = gsd_mm(camera, s.points[idx], s.normals[idx], tan)
        cidx, _ = self.crack_cull.visible(cam, labels)
        ctan = (self.crack_tangents[0][cidx], self.crack_tangents[1][cidx])
        cg = gsd_mm(camera, s.crack_points[cidx], s.crack_normals[cidx], ctan)
        return Seen(idx, g, c, cidx, s.crack_width_mm[cidx] / cg, labels.depth, cam)

    def close(self) -> None:
        self.occlusion.release()


def _group_key(instance: np.ndarray, facade: np.ndarray) -> np.ndarray:
    return instance.astype(np.int64) * 8 + facade.astype(np.int64)


@dataclass
class PlanAccumulator:
    """Per-sample sums over a plan's views (module docstring)."""

    n: int
    m: int
    gsd_target_mm: float
    cos_limit: float
    seen: np.ndarray = field(init=False)
    good: np.ndarray = field(init=False)
    best_gsd: np.ndarray = field(init=False)
    crack_px: np.ndarray = field(init=False)
    views: list[Seen] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.seen = np.zeros(self.n, np.int32)
        self.good = np.zeros(self.n, np.int32)
        self.best_gsd = np.full(self.n, np.inf)
        self.crack_px = np.zeros(self.m)

    def add(self, s: Seen, keep_view: bool = True) -> None:
        # a view sees a sample at most once: plain fancy indexing, no ufunc.at
        self.seen[s.index] += 1
        ok = (s.gsd_mm <= self.gsd_target_mm) & (s.cos_inc >= self.cos_limit)
        self.good[s.index[ok]] += 1
        self.best_gsd[s.index] = np.minimum(self.best_gsd[s.index], s.gsd_mm)
        self.crack_px[s.crack_index] = np.maximum(self.crack_px[s.crack_index], s.crack_px)
        if keep_view:
            self.views.append(s)


def exterior_cameras(surface: Surface, size: int = 1024, distance_m: float = 300.0) -> list[Camera]:
    """The cameras that tell the inspectable surface (module docstring)."""
    lo, hi = surface.points.min(axis=0), surface.points.max(axis=0)
    centre = (lo + hi) / 2
    radius = float(np.linalg.norm(hi - lo) / 2) * 1.05
    f = size / 2 / (radius / distance_m)
    K = np.array([[f, 0, (size - 1) / 2], [0, f, (size - 1) / 2], [0, 0, 1.0]])
    cams = []
    for az, el in EXTERIOR_DIRECTIONS:
        a, e = np.radians(az), np.radians(el)
        d = np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])
        R, t = look_at(centre + distance_m * d, centre)
        cams.append(Camera(K, size, size, R, t, distance_m - 2 * radius, distance_m + 2 * radius))
    reach = float(np.linalg.norm(hi[:2] - lo[:2]) / 2) + 3.0
    fg = size / 2 / np.tan(np.radians(55))  # 110 deg across
    Kg = np.array([[fg, 0, (size - 1) / 2], [0, fg, (size - 1) / 2], [0, 0, 1.0]])
    for az in EXTERIOR_GROUND_AZIMUTHS:
        a = np.radians(az)
        eye = np.array([centre[0] + reach * np.cos(a), centre[1] + reach * np.sin(a), lo[2] + 1.5])
        target = np.array([centre[0], centre[1], eye[2] + reach * np.tan(np.radians(35))])
        R, t = look_at(eye, target)
        cams.append(Camera(Kg, size, size, R, t, 0.05, 4 * (radius + reach)))
    return cams


def mark_exterior(renderer, scene: Scene, surface: Surface, size: int = 1024) -> Surface:
    """``surface`` with ``exterior`` set (module docstring)."""
    cos_limit = np.cos(np.radians(EXTERIOR_INCIDENCE_DEG))
    ext = np.zeros(len(surface), bool)
    crack_ext = np.zeros(len(surface.crack_width_mm), bool)
    cull = Culler(surface.points, surface.normals, surface.instance)
    crack_cull = Culler(surface.crack_points, surface.crack_normals, surface.crack_instance)
    for cam in exterior_cameras(surface, size):
        labels = render_labels(renderer, scene, cam, int(SceneClass.BUILDING), normals=True)
        idx, c = cull.visible(cam, labels, strict=True)
        ext[idx[c >= cos_limit]] = True
        cidx, cc = crack_cull.visible(cam, labels, strict=True)
        crack_ext[cidx[cc >= cos_limit]] = True
    return Surface(**{**surface.__dict__, "exterior": ext, "crack_exterior": crack_ext})


def exterior_only(surface: Surface) -> Surface:
    if surface.exterior is None or surface.crack_exterior is None:
        raise ValueError("surface: exterior not marked (mark_exterior)")
    return surface.subset(surface.exterior, surface.crack_exterior)


def overlap(a: Seen, b: Seen, step: int = 8) -> float:
    """Share of what view ``a`` sees (its depth on a grid every ``step`` pixels, back-
    projected: the building and its context) that view ``b`` also sees: inside ``b``'s
    image, with ``b``'s depth at that pixel within ``OVERLAP_TOL_M`` + 2 % of the point's
    depth (not hidden)."""
    cam = a.camera
    ys, xs = np.mgrid[step // 2 : cam.height : step, step // 2 : cam.width : step]
    z = a.depth[ys, xs]
    hit = z > 0
    if not hit.any():
        return 0.0
    xs, ys, z = xs[hit], ys[hit], z[hit].astype(np.float64)
    Kinv = np.linalg.inv(cam.K)
    rays = np.column_stack([xs, ys, np.ones_like(xs)]).astype(np.float64) @ Kinv.T
    pc = rays * z[:, None]
    world = (pc - cam.t) @ cam.R  # R^T (p - t)
    cb = b.camera
    X = world @ cb.R.T + cb.t
    zb = X[:, 2]
    front = zb > cb.near
    u = np.where(
        front,
        (cb.K[0, 0] * X[:, 0] + cb.K[0, 1] * X[:, 1]) / np.where(front, zb, 1) + cb.K[0, 2],
        -1,
    )
    v = np.where(front, cb.K[1, 1] * X[:, 1] / np.where(front, zb, 1) + cb.K[1, 2], -1)
    px, py = np.floor(u + 0.5), np.floor(v + 0.5)
    inside = front & (px >= 0) & (px < cb.width) & (py >= 0) & (py < cb.height)
    found = np.zeros(len(z))
    found[inside] = b.depth[py[inside].astype(np.int64), px[inside].astype(np.int64)]
    tol = OVERLAP_TOL_M + zb * 0.02
    seen = inside & (found > 0) & (np.abs(found - zb) <= tol)
    return float(seen.mean())


def tracks(views: Sequence[Camera], dz_m: float = 0.5) -> list[int]:
    """Track number of each view in flight order: a new track starts where the camera's
    height changes by more than ``dz_m`` (a ring, a row of a facade pass)."""
    out, k = [], 0
    for i, cam in enumerate(views):
        if i and abs(cam.center[2] - views[i - 1].center[2]) > dz_m:
            k += 1
        out.append(k)
    return out


def overlaps(seen: Sequence[Seen]) -> tuple[float, float]:
    """(front, side) overlap: the mean overlap between consecutive views of a track, and
    the mean over views of their largest overlap with a view of another track (NaN where
    there is no such pair)."""
    cams = [s.camera for s in seen]
    tr = tracks(cams)
    front = [overlap(seen[i], seen[i + 1]) for i in range(len(seen) - 1) if tr[i] == tr[i + 1]]
    side = []
    centres = np.array([c.center for c in cams]) if cams else np.zeros((0, 3))
    for i in range(len(seen)):
        others = [j for j in range(len(seen)) if tr[j] != tr[i]]
        if not others:
            continue
        near = sorted(others, key=lambda j: float(np.linalg.norm(centres[j] - centres[i])))[:4]
        side.append(max(overlap(seen[i], seen[j]) for j in near))
    return (
        float(np.mean(front)) if front else float("nan"),
        float(np.mean(side)) if side else float("nan"),
    )
