"""A prepared scene reads back as it was made: every mesh array and map equal, maps
shared where they were shared, and its upload plan equal to a new plan of the read
meshes. The damaged testbed renders the same bits cold and warm."""

from __future__ import annotations

import numpy as np
import pytest

from rastergen.render.upload import mip_chain, plan_upload
from rastergen.store import container
from rastergen.store.prepared import PreparedScene, decode, encode


def _roundtrip(p: PreparedScene, tmp_path) -> PreparedScene:
    meta, arrays = encode(p)
    container.write(tmp_path / "e.rgscene", meta, arrays)
    return decode(*container.read(tmp_path / "e.rgscene"))


def test_a_prepared_scene_reads_back_equal_and_plans_the_same(
    tmp_path, tiny, same_scene, same_plan
):
    made = tiny()
    read = _roundtrip(made, tmp_path)
    same_scene(made, read)
    # a face and its relief share one material and one damage map again
    wall, relief = read.meshes[0], read.meshes[1]
    assert wall.material is relief.material and wall.damage_map is relief.damage_map
    # the read meshes plan to the very plan that was stored
    same_plan(plan_upload(read.meshes), made.plan)
    # the relief's two coarser levels are in the plan, after every group's run
    assert made.plan.lods is not None and made.plan.lods.level.tolist() == [0, 1, 2]
    ends = max(g.first + g.count for g in made.plan.groups)
    assert (made.plan.lods.first[1:] >= ends).all()
    # every kind of map layout was exercised: a page and textures of their own
    assert {t.kind for t in made.plan.textures} == {"base", "surface", "crack"}
    assert len(made.plan.textures) > 3


def test_mip_levels_are_box_averages_in_linear_light():
    rng = np.random.default_rng(1)
    a = rng.integers(0, 256, (40, 24, 4), dtype=np.uint8)
    levels = mip_chain(a, srgb=True)
    assert [x.shape[:2] for x in levels] == [(40, 24), (20, 12), (10, 6), (5, 3), (2, 1), (1, 1)]

    def lin(c):
        c = c / 255.0
        return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)

    def srgb(x):
        return np.where(x <= 0.0031308, 12.92 * x, 1.055 * x ** (1 / 2.4) - 0.055) * 255

    want = srgb(lin(a[..., :3].astype(float)).reshape(20, 2, 12, 2, 3).mean((1, 3)))
    assert np.abs(levels[1][..., :3] - want).max() <= 1.0  # 16-bit linear intermediates
    alpha = a[..., 3].astype(float).reshape(20, 2, 12, 2).mean((1, 3))
    assert np.abs(levels[1][..., 3] - alpha).max() <= 1.0  # alpha as stored
    plain = mip_chain(a, srgb=False)
    assert (
        np.abs(plain[1].astype(float) - a.astype(float).reshape(20, 2, 12, 2, 4).mean((1, 3))).max()
        <= 0.5
    )


@pytest.mark.gl
def test_the_testbed_renders_the_same_bits_cold_and_warm(tmp_path):
    """Cold (made in this process, no cache), then made into an empty cache, then read
    from it: every pass of every camera bit-identical, RGB included."""
    from rastergen.testing import Testbed, assert_labels_equal

    frames = []
    for cache in (False, True, True):
        with Testbed.open(cache_dir=tmp_path / "cache", cache=cache) as bed:
            cams = bed.cameras(3) + bed.views()[:2]
            frames.append([bed.render(c) for c in cams])
            assert ("open" in bed.timing.seconds) == cache
    warm_timing = bed.timing.seconds
    assert "materials" not in warm_timing and "global analysis" not in warm_timing
    for other in frames[1:]:
        for a, b in zip(frames[0], other, strict=True):
            assert_labels_equal(a, b)
            assert np.array_equal(a["rgb"], b["rgb"])
    assert any((f["damage"] == 1).any() for f in frames[0])  # cracks in view


def test_only_a_page_mesh_with_cracks_draws_the_crack_field(tiny):
    """The cracked wall and its relief share a page (one base texture, whose crack field
    the wall's cracks are on); the relief has no cracks, so its draw group gets no crack
    field and skips the CRACK variant's fetches."""
    made = tiny()
    plan, meshes = made.plan, made.meshes
    wall, relief = meshes[0], meshes[1]
    assert wall.crack_map is not None and relief.crack_map is None
    page = [g for g in plan.groups if g.page and g.damage is not None]
    cut = [g for g in page if g.cut]
    inside = [g for g in page if g.inside]
    assert len(cut) == 1 and len(inside) == 1
    assert cut[0].base == inside[0].base  # the same page
    assert cut[0].crack is not None and inside[0].crack is None
