"""Texture pages: packing geometry, and pages drawing what separate textures draw."""

import numpy as np
import pytest

from rastergen.render.pages import ALIGN, PAD, Placement, pack, paste


def test_pack_places_every_map_aligned_padded_and_apart():
    rng = np.random.default_rng(3)
    sizes = [(int(w), int(h)) for w, h in rng.integers(1, 700, (120, 2))] + [(5000, 40)]
    pages, places = pack(sizes, 2048)
    assert places[-1] is None  # wider than a page: keeps its own texture
    cells = []
    for (w, h), p in zip(sizes, places, strict=True):
        if p is None:
            continue
        assert (p.width, p.height) == (w, h)
        x0, y0 = p.x - PAD, p.y - PAD
        assert x0 % ALIGN == 0 and y0 % ALIGN == 0
        pw, ph = pages[p.page]
        assert x0 >= 0 and y0 >= 0 and p.x + w + PAD <= pw and p.y + h + PAD <= ph
        cells.append((p.page, x0, y0, p.x + w + PAD, p.y + h + PAD))
    assert len(cells) == len(sizes) - 1
    for i, a in enumerate(cells):  # padded rectangles never overlap
        for b in cells[i + 1 :]:
            if a[0] == b[0]:
                assert a[3] <= b[1] or b[3] <= a[1] or a[4] <= b[2] or b[4] <= a[2]
    used = sum((w + 2 * PAD) * (h + 2 * PAD) for (w, h), p in zip(sizes, places, strict=True) if p)
    assert used / sum(w * h for w, h in pages) > 0.6  # shelves fill their pages


def test_remap_and_paste_keep_every_texel_under_its_uv():
    image = np.arange(7 * 5, dtype=np.uint8).reshape(7, 5)  # GL orientation, 5 wide
    place = Placement(0, PAD + 16, PAD, 5, 7)
    page = np.zeros((48, 48), np.uint8)
    paste(page, place, image)
    # texel centres of the map land on the same texel of the page
    jj, ii = np.mgrid[0:7, 0:5]
    uv = np.stack([(ii.ravel() + 0.5) / 5, (jj.ravel() + 0.5) / 7], -1)
    st = place.remap(uv, (48, 48)) * 48
    got = page[np.floor(st[:, 1]).astype(int), np.floor(st[:, 0]).astype(int)]
    assert np.array_equal(got, image.ravel())
    # the padding repeats the edge (clamp-to-edge sampling)
    assert np.array_equal(page[place.y - PAD, place.x : place.x + 5], image[0])
    assert np.array_equal(page[place.y : place.y + 7, place.x + 5 + PAD - 1], image[:, -1])


@pytest.mark.gl
def test_pages_render_what_separate_textures_render(renderer):
    import cv2

    from rastergen.cameras import Camera, look_at
    from rastergen.geometry.mesh import MeshBuilder
    from rastergen.render.raster import RasterRenderer
    from rastergen.scene import Material, Scene, SceneMesh

    rng = np.random.default_rng(5)

    def smooth(h, w, lo=0, hi=256):  # mipmaps of NPOT and of aligned maps differ in noise
        small = rng.integers(lo, hi, (6, 6, 3)).astype(np.float32)
        return np.clip(cv2.resize(small, (w, h), interpolation=cv2.INTER_CUBIC), 0, 255)

    meshes = []
    for k in range(6):  # boxes with maps of different sizes, half of them with damage
        b = MeshBuilder(0.01 * (k + 1))
        x = 1.2 * k - 3
        b.box("", (x, 0.0, 0.0), (x + 1.0, 0.4 + 0.1 * k, 1.5 + 0.2 * k))
        m, _, (w, h) = b.build()
        mat = Material(
            f"m{k}",
            (1, 1, 1, 1),
            1.0,
            1.0,
            base_color_map=smooth(h, w).astype(np.uint8),
            normal_map=smooth(h, w, 100, 156).astype(np.uint8),
            metallic_roughness_map=smooth(h, w).astype(np.uint8),
        )
        damage = rng.integers(0, 2, (h, w), dtype=np.uint8) if k % 2 else None
        v, n, uv = (np.asarray(a, np.float32) for a in (m.vertices, m.normals, m.uvs))
        faces = m.faces.astype(np.uint32)
        meshes.append(SceneMesh(f"b{k}", v, n, uv, faces, mat, 4, k + 1, 0, damage))
    scene = Scene(tuple(meshes))
    views = [  # from afar (minified: mipmaps), and close-ups (magnified)
        ((1.0, -7.0, 3.0), (0.0, 0.0, 1.0), 60.0),
        ((-2.5, -1.2, 0.8), (-2.5, 0.0, 0.8), 40.0),
        ((-1.3, -0.8, 0.9), (-1.3, 0.0, 0.9), 40.0),
    ]
    with RasterRenderer(texture_pages=False) as own:
        assert own.scene_stats(scene)["draws"] == 6
        for k, (eye, at, fov) in enumerate(views):
            R, t = look_at(eye, at)
            cam = Camera.from_fov(96, 64, fov, R, t, near=0.1, far=50.0)
            ref = own.render(scene, cam)
            got = renderer.render(scene, cam)
            for name in ("instance", "component_class", "damage", "depth", "normals"):
                assert np.array_equal(got[name], ref[name]), name
            diff = np.abs(got["rgb"].astype(int) - ref["rgb"]).max(-1)
            if k == 0:  # mipmaps of NPOT maps and of the page's aligned cells differ a
                # little (Mesa rounds NPOT levels down); each box's mean colour agrees
                assert got["damage"].any()
                for i in range(1, 7):
                    on = ref["instance"] == i
                    assert on.sum() > 100
                    gap = got["rgb"][on].mean(0) - ref["rgb"][on].mean(0)
                    assert np.abs(gap).max() < 3, i
            else:
                assert np.mean(diff <= 8) > 0.99 and diff.mean() < 0.5
    assert renderer.scene_stats(scene)["draws"] < 6
