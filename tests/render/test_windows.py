"""Windows (rastergen.render.windows): rooms behind the glass by interior mapping, the
block mirrored in it; RGB only, every label as it was."""

import numpy as np
import pytest

from rastergen.cameras import Camera, look_at
from rastergen.constants import GLASS_TRANSMISSION, GLOSSY_BELOW
from rastergen.core.sky import Sun
from rastergen.geometry import build_building
from rastergen.geometry.scene_mesh import window_rooms
from rastergen.labels import SCENE, ComponentClass
from rastergen.render.brdf import env_brdf_terms
from rastergen.render.raster import RasterRenderer
from rastergen.scene import Scene, scene_from_building
from rastergen.spec import BuildingSpec

pytestmark = pytest.mark.gl

NEIGHBOUR = SCENE.by_name("neighbour").id
SPEC = {
    "stories": 2,
    "bays_x": 2,
    "bays_y": 1,
    "openings": {"south": {"typical": {"kind": "window", "width": 2.0, "height": 1.6}}},
}


@pytest.fixture(scope="module")
def building():
    return build_building(BuildingSpec.model_validate(SPEC), texel_mm=40.0)


@pytest.fixture(scope="module")
def interiors():
    with RasterRenderer(windows="interior") as r:
        yield r


def _pane(building, story: int, bay: int):
    name = f"window_pane/south/s{story}/b{bay}"
    return next(c for c in building.components if c.name == name)


def _wall(box_mesh, name: str, x0: float, x1: float, y: float, height: float, colour):
    """A neighbour's facade: a thin box across the street, casting no shadow."""
    lo, hi = (x0, y - 0.2, 0.0), (x1, y + 0.2, height)
    return box_mesh(name, lo, hi, NEIGHBOUR, colour, casts_shadow=False)


def test_every_pane_has_the_room_behind_its_wall_panel(small_building):
    """A room spans its wall's panel and runs along the facade as seen from outside
    (along = up x outward normal, the frame window.glsl rebuilds from the normal)."""
    rooms = window_rooms(small_building)
    panes = [c for c in small_building.components if c.cls == ComponentClass.WINDOW_PANE]
    assert panes and set(rooms) == {c.instance_id for c in panes}
    walls = {c.instance_id: c for c in small_building.components}
    for pane in panes:
        room, wall = rooms[pane.instance_id], walls[pane.parent]
        outward = np.cross(wall.panel.u, wall.panel.v)
        assert np.allclose(room.along, np.cross((0.0, 0.0, 1.0), outward))
        assert np.isclose((pane.mesh.normals @ outward).max(), 1.0)  # its front faces out
        xy = room.coordinates(pane.mesh.vertices)
        assert (xy >= -1e-4).all() and (xy[:, 0] <= room.width + 1e-4).all()
        assert (xy[:, 1] <= room.height + 1e-4).all()


def _pane_view(building, eye_x: float, size=(200, 150)):
    """A camera 4 m in front of the ground story's first south window, looking north,
    and the pane's rectangle in its image."""
    pane = _pane(building, 1, 0)
    lo, hi = pane.mesh.vertices.min(0), pane.mesh.vertices.max(0)
    centre = (lo + hi) / 2
    eye = np.array([centre[0] + eye_x, centre[1] - 4.0, centre[2]])
    R, t = look_at(eye, eye + np.array([0.0, 1.0, 0.0]), (0, 0, 1))
    return Camera.from_fov(*size, 50, R, t, near=0.2, far=200), pane.instance_id


def _in_pane_frame(frame, iid: int) -> np.ndarray:
    """The pane's pixels from its left edge on (the eye moves parallel to a facade that
    faces it: the whole pane moves in the image by the same number of pixels)."""
    rows, cols = np.nonzero(frame["instance"] == iid)
    r0, r1, c0 = rows.min() + 3, rows.max() - 3, cols.min() + 3
    return frame["rgb"][r0:r1, c0 : c0 + 70].astype(float).mean(-1)


def test_rooms_shift_with_the_view_while_every_label_stays(building, interiors, renderer):
    """Parallax: moving the eye 0.5 m along the facade, the room's image moves across the
    pane in the same direction, by what its back wall's depth gives (the closed form of
    a point that far behind the glass); plain glass shows no such motion. Labels are the plain
    renderer's, bit for bit."""
    scene = scene_from_building(building, sun=Sun((-0.2620, -0.7198, 0.6428)))
    a_cam, iid = _pane_view(building, 0.0)
    step = 0.5
    b_cam, _ = _pane_view(building, step)
    f = a_cam.K[0, 0]
    best = {}
    for name, r in (("interior", interiors), ("plain", renderer)):
        a, b = r.render(scene, a_cam), r.render(scene, b_cam)
        pa, pb = _in_pane_frame(a, iid), _in_pane_frame(b, iid)
        # the room's content in B is A's shifted right by k pixels of the pane frame
        costs = [np.abs(pb[:, k + 5 : k + 45] - pa[:, 5:45]).mean() for k in range(0, 20)]
        best[name] = (int(np.argmin(costs)), costs)
        if name == "interior":
            labels = {p: a[p] for p in a.arrays if p != "rgb"}
    plain = renderer.render(scene, a_cam)
    for p, arr in labels.items():
        assert np.array_equal(arr, plain[p]), p
    k, costs = best["interior"]
    # a point z behind the glass moves by step * z / (4 m + z) across the pane: most of
    # this pane shows the room's back wall, D behind the glass
    depth = window_rooms(building)[iid].depth
    back_px = step * depth / (4.0 + depth) * f / 4.0
    assert abs(k - back_px) <= 1.5, (k, back_px, costs)
    assert costs[k] < 0.6 * costs[0]  # clearly better than no motion at all
    # flat glass: the same (a smooth sky) from either eye, within a grey level
    assert max(best["plain"][1]) < 1.0, best["plain"]  # measured: 0.81
    assert costs[0] > 1.5  # the rooms move clearly (measured: 2.1 grey levels)


def test_the_glass_mirrors_the_block_across_the_street(building, interiors, renderer, box_mesh):
    """A neighbour facade behind the camera shows in the panes in its own colour
    (red or blue) with rooms on, and not at all in plain glass (which mirrors the sky)."""
    lo, hi = building.bounds()
    pane = _pane(building, 2, 1)
    c = pane.mesh.vertices.mean(0)
    # a grazing view from the south-west: the mirror ray leaves towards the south-east
    eye = c + np.array([-5.0, -3.0, 0.0])
    R, t = look_at(eye, c, (0, 0, 1))
    cam = Camera.from_fov(160, 120, 40, R, t, near=0.2, far=300)
    frames = {}
    for colour, rgb in (("red", (0.8, 0.02, 0.02)), ("blue", (0.02, 0.02, 0.8))):
        wall = _wall(box_mesh, "across", lo[0] - 30, hi[0] + 30, lo[1] - 12.0, 20.0, rgb)
        base = scene_from_building(building, sun=Sun((0.1710, 0.4698, 0.8660)))
        scene = Scene((*base.meshes, wall), sun=base.sun, sky=base.sky)
        for name, r in (("interior", interiors), ("plain", renderer)):
            frames[name, colour] = r.render(scene, cam, passes=("rgb", "instance"))
    mask = frames["plain", "red"]["instance"] == pane.instance_id
    assert mask.sum() > 200
    assert np.array_equal(frames["plain", "red"]["rgb"][mask], frames["plain", "blue"]["rgb"][mask])
    red = frames["interior", "red"]["rgb"][mask].astype(float)
    blue = frames["interior", "blue"]["rgb"][mask].astype(float)
    # red minus blue: positive in the red street, negative in the blue one
    assert (red[:, 0] - red[:, 2]).mean() - (blue[:, 0] - blue[:, 2]).mean() > 10.0


@pytest.mark.parametrize("angle", [20.0, 65.0])
def test_the_glass_mirrors_with_the_strength_of_its_fresnel_reflectance(building, box_mesh, angle):
    """Clear glass is a mirror of the block (as the path tracer's clear glass): between
    two neighbour facades of different albedo across the street, a pane pixel's linear
    radiance changes by the glass's reflectance at its n.v times the change of the
    facade's own radiance (measured by a camera looking at the mirrored point). The
    reflectance's closed form: GLASS_TRANSMISSION of the pane reflects by Schlick's
    Fresnel, the dirty rest by the GGX lobe's directional albedo (integrated here, not
    read from the shader's table) times the share of its light that is the mirrored
    environment (1 - r / GLOSSY_BELOW). Seen from 20 and 65 degrees off the normal (the
    reflectance triples across the pane in the oblique view)."""
    pane = _pane(building, 2, 1)
    lo, hi = building.bounds()
    c = pane.mesh.vertices.mean(0)
    theta = np.radians(angle)
    to_eye = np.array([-np.sin(theta), -np.cos(theta), 0.0])
    mirrored = np.array([np.sin(theta), -np.cos(theta), 0.0])
    R, t = look_at(c + 3.0 * to_eye, c, (0, 0, 1))
    at_pane = Camera.from_fov(160, 120, 40, R, t, near=0.2, far=300)
    R, t = look_at(c + 0.3 * mirrored, c + 10.0 * mirrored, (0, 0, 1))
    at_wall = Camera.from_fov(64, 48, 10, R, t, near=0.2, far=300)
    sun = Sun((0.1710, 0.4698, 0.8660))  # from the north: the facade across is sunlit
    pane_l, wall_l = [], []
    with RasterRenderer(windows="interior", linear_rgb=True) as r:
        for albedo in (0.15, 0.6):
            wall = _wall(
                box_mesh, "across", lo[0] - 40, hi[0] + 40, lo[1] - 12.0, 20.0, (albedo,) * 3
            )
            base = scene_from_building(building, sun=sun)
            scene = Scene((*base.meshes, wall), sun=base.sun, sky=base.sky)
            a = r.render(scene, at_pane, passes=("rgb", "instance"))
            mask = a["instance"] == pane.instance_id
            assert mask.sum() > 300
            pane_l.append(a.radiance[mask])
            b = r.render(scene, at_wall, passes=("rgb", "scene"))
            assert (b["scene"][20:28, 28:36] == NEIGHBOUR).all()  # the mirrored point
            wall_l.append(b.radiance[20:28, 28:36].reshape(-1, 3))
    wall_change = wall_l[1].mean(0) - wall_l[0].mean(0)
    assert np.ptp(wall_l[1] - wall_l[0], axis=0).max() < 0.02 * wall_change.min()  # uniform
    # the pane's pixels whose mirrored ray meets that facade (ray geometry; the lower
    # ones of the oblique view mirror the street in front of it)
    eye, rays = at_pane.rays()
    normal = pane.mesh.normals[0].astype(float)  # the pane is flat
    d = rays[mask]
    on_pane = eye + d * (((c - eye) @ normal) / (d @ normal))[:, None]
    mirror = d - 2.0 * (d @ normal)[:, None] * normal
    face_y = lo[1] - 12.0 + 0.2
    hit = on_pane + mirror * ((face_y - on_pane[:, 1]) / mirror[:, 1])[:, None]
    sees = (hit[:, 2] > 0.5) & (hit[:, 2] < 19.5)
    assert sees.sum() > 300
    measured = ((pane_l[1] - pane_l[0]) / wall_change)[sees]
    rough = next(m.material.roughness for m in base.meshes if m.name == pane.name)
    nov = -d[sees] @ normal
    fresnel = 0.04 + 0.96 * (1.0 - nov) ** 5
    a_term, b_term = env_brdf_terms(np.full(nov.shape, max(rough, 0.03)), nov)
    lobe = (0.04 * a_term + b_term) * (1.0 - rough / GLOSSY_BELOW)
    expected = GLASS_TRANSMISSION * fresnel + (1.0 - GLASS_TRANSMISSION) * lobe
    ratio = measured / expected[:, None]
    assert np.allclose(ratio.mean(0), 1.0, atol=0.04), ratio.mean(0)
    # pixel by pixel (within the environment map's texels and the bilinear filter)
    assert np.median(np.abs(ratio - 1.0)) < 0.05


def test_mirrored_rays_pass_over_a_low_roof_to_what_stands_behind_it(building, box_mesh):
    """The environment map is marched as a distance impostor: a pane mirrors a low block
    across the street, the tall one behind it where its rays pass over the low roof, and
    the sky above both, pixel by pixel as rays cast with trimesh through the same pixels
    find them (a proxy box at the first facade sent every ray over the low roof to
    whatever the capture point sees at that height). Which block a pixel mirrors: the
    pixel brightens when that block alone does."""
    import trimesh

    pane = _pane(building, 1, 1)
    lo, hi = building.bounds()
    pl, ph = pane.mesh.vertices.min(0), pane.mesh.vertices.max(0)
    c = (pl + ph) / 2
    eye = c + np.array([0.4, -1.2, -1.0])  # below the pane: it mirrors rays going up
    R, t = look_at(eye, c, (0, 0, 1))
    cam = Camera.from_fov(120, 120, 70, R, t, near=0.1, far=300)
    sun = Sun((0.1710, 0.4698, 0.8660))
    # two blocks of neighbours across the street: their near facades, depths, heights
    walls = {"low": (lo[1] - 8.0, 6.0, 4.0), "tall": (lo[1] - 20.0, 10.0, 16.0)}

    def scene(bright: str | None) -> Scene:
        meshes = [
            box_mesh(
                k,
                (lo[0] - 40, y - depth, 0.0),
                (hi[0] + 40, y, h),
                NEIGHBOUR,
                (0.8 if k == bright else 0.1,) * 3,
                casts_shadow=False,
            )
            for k, (y, depth, h) in walls.items()
        ]
        base = scene_from_building(building, sun=sun)
        return Scene((*base.meshes, *meshes), sun=base.sun, sky=base.sky)

    with RasterRenderer(windows="interior", linear_rgb=True) as r:
        frames = {k: r.render(scene(k), cam, passes=("rgb", "instance")) for k in (None, *walls)}
    mask = frames[None]["instance"] == pane.instance_id
    lift = {k: (frames[k].radiance - frames[None].radiance)[mask].mean(-1) for k in walls}
    seen = np.select([lift["low"] > 2e-3, lift["tall"] > 2e-3], [1, 2], 0)
    # the reference: the mirrored ray through each pixel, cast at the walls and the ground
    others = [m for m in scene(None).meshes if m.scene_class != 1]
    mesh = trimesh.util.concatenate(
        [trimesh.Trimesh(m.vertices, m.faces, process=False) for m in others]
    )
    owner = np.concatenate([np.full(len(m.faces), k) for k, m in enumerate(others)])
    origin, rays = cam.rays()
    normal = pane.mesh.normals[0].astype(float)
    d = rays[mask]
    on_pane = origin + d * (((c - origin) @ normal) / (d @ normal))[:, None]
    mirror = d - 2.0 * (d @ normal)[:, None] * normal
    tri = mesh.ray.intersects_first(on_pane + 0.01 * mirror, mirror)
    names = np.array([m.name for m in others] + ["sky"])
    hit = names[np.where(tri >= 0, owner[tri], len(others))]
    truth = np.select([hit == "low", hit == "tall"], [1, 2], 0)
    for k in (0, 1, 2):  # every case is on the pane: the sky, either wall
        assert (truth == k).sum() > 200, (k, np.unique(hit, return_counts=True))
    # agreement away from the boundaries, where one texel of the map spans both sides
    rows, cols = np.nonzero(mask)
    grid = np.full(mask.shape, -1)
    grid[rows, cols] = truth
    inner = np.ones(len(rows), bool)
    for dr, dc in ((-2, 0), (2, 0), (0, -2), (0, 2)):
        rr, cc = np.clip(rows + dr, 0, mask.shape[0] - 1), np.clip(cols + dc, 0, mask.shape[1] - 1)
        inner &= grid[rr, cc] == truth
    conf = np.zeros((3, 3), int)  # truth x seen: sky, low, tall
    np.add.at(conf, (truth[inner], seen[inner]), 1)
    assert (seen[inner] == truth[inner]).mean() > 0.97, conf  # measured: 0.995


def test_rooms_are_the_same_in_every_renderer(building, interiors):
    """Every room is drawn from its pane's id: a second renderer gives the same bits."""
    scene = scene_from_building(building, sun=Sun((0.2962, -0.8138, 0.5000)))
    cam, _ = _pane_view(building, 0.5, (120, 90))
    first = interiors.render(scene, cam, passes=("rgb",))["rgb"]
    with RasterRenderer(windows="interior") as other:
        assert np.array_equal(other.render(scene, cam, passes=("rgb",))["rgb"], first)


def test_an_unknown_window_mode_is_refused():
    from rastergen.render.frame import RenderError

    with pytest.raises(RenderError, match="windows: 'glass'; allowed: 'plain', 'interior'"):
        RasterRenderer(windows="glass")


def test_panes_into_one_grid_cell_share_its_room(building):
    """A corner room opens on two facades and, one bay deep, on both long sides: its
    panes share a cell id and reach from their glass to the column faces across."""
    rooms = window_rooms(building)
    by_name = {c.name: rooms[c.instance_id] for c in building.components if c.instance_id in rooms}
    corner = {by_name[f"window_pane/{f}/s1/b0"].cell for f in ("south", "north")}
    assert len(corner) == 1
    assert by_name["window_pane/south/s1/b0"].cell != by_name["window_pane/south/s1/b1"].cell
    assert by_name["window_pane/south/s2/b0"].cell != by_name["window_pane/south/s1/b0"].cell
    half = building.spec.column.width_y / 2
    depth = building.spec.y_lines[1] - half  # the glass stands on the facade's grid line
    assert by_name["window_pane/south/s1/b0"].depth == pytest.approx(depth, abs=0.01)


def test_a_cube_lookup_sees_what_the_face_camera_saw_along_that_direction(interiors):
    """``cube_faces`` puts each face camera's image into the GL's cube map conventions:
    the GL's lookup along a direction (its own face selection, texel for texel) returns
    the texel that the camera facing that way projects the direction to."""
    import moderngl

    from rastergen.render.windows import cube_faces, face_cameras

    n = 8
    cams = face_cameras(np.zeros(3), n)
    rows, cols = np.mgrid[0:n, 0:n].astype(np.float32)
    faces = [np.stack([np.full((n, n), k, np.float32), rows, cols], -1) for k in range(6)]
    rng = np.random.default_rng(3)
    d = rng.normal(size=(4000, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    # the face of the largest axis, and the pixel its camera projects d to (the world
    # point d from the capture point at the origin)
    axis = np.argmax(np.abs(d), axis=1)
    face = 2 * axis + (d[np.arange(len(d)), axis] < 0)
    xy = np.stack([cams[k].project(p[None])[0, :2] for k, p in zip(face, d, strict=True)])
    second = np.sort(np.abs(d), axis=1)[:, 1]
    clear = (np.abs(d).max(1) - second > 0.02) & (np.abs(xy - np.rint(xy)) < 0.45).all(1)
    d, face, xy = d[clear], face[clear], np.rint(xy[clear])
    ctx = interiors.ctx
    with ctx:
        cube = ctx.texture_cube((n, n), 3, dtype="f4")
        for k, data in enumerate(cube_faces(faces)):
            cube.write(k, data)
        cube.filter = (moderngl.NEAREST, moderngl.NEAREST)
        dirs = ctx.texture((len(d), 1), 3, d.astype(np.float32).tobytes(), dtype="f4")
        out = ctx.texture((len(d), 1), 4, dtype="f4")
        fbo = ctx.framebuffer([out])
        prog = ctx.program(
            vertex_shader="""#version 330 core
                in vec2 in_ndc;
                void main() { gl_Position = vec4(in_ndc, 0.0, 1.0); }""",
            fragment_shader="""#version 330 core
                uniform samplerCube u_cube;
                uniform sampler2D u_dirs;
                out vec4 out_texel;
                void main() {
                    vec3 d = texelFetch(u_dirs, ivec2(gl_FragCoord.xy), 0).xyz;
                    out_texel = vec4(textureLod(u_cube, d, 0.0).rgb, 1.0);
                }""",
        )
        quad = ctx.buffer(np.array([-1, -1, 3, -1, -1, 3], np.float32).tobytes())
        vao = ctx.vertex_array(prog, [(quad, "2f", "in_ndc")])
        cube.use(location=0)
        dirs.use(location=1)
        prog["u_cube"].value, prog["u_dirs"].value = 0, 1
        fbo.use()
        fbo.viewport = (0, 0, len(d), 1)
        vao.render(moderngl.TRIANGLES)
        got = np.frombuffer(fbo.read(components=4, dtype="f4"), np.float32).reshape(-1, 4)
        for obj in (vao, quad, prog, fbo, out, dirs, cube):
            obj.release()
    assert len(d) > 3000
    assert np.array_equal(got[:, 0], face)  # the face
    assert np.array_equal(got[:, 1], xy[:, 1])  # the camera image's row
    assert np.array_equal(got[:, 2], xy[:, 0])  # and column
