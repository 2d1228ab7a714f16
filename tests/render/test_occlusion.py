"""The occlusion pass shows what the exact label pass shows: the same depth and instance
bit for bit at every pixel of the damaged testbed, except where the label pass sees a
spall's relief (left out of the occlusion pass, its hole drawn closed)."""

from __future__ import annotations

import numpy as np
import pytest

from rastergen.labels import DAMAGE
from rastergen.render.occlusion import OcclusionPass

pytestmark = pytest.mark.gl
SPALL, REBAR = DAMAGE.by_name("spall").id, DAMAGE.by_name("rebar").id


def test_the_occlusion_pass_equals_the_label_pass_outside_spall_reliefs(rastergen_testbed):
    bed = rastergen_testbed
    meshes = [m for m in bed.scene.meshes if not m.inside_spall]
    occ = OcclusionPass.of_meshes(bed.renderer, meshes)
    try:
        cams = (bed.cameras(3, 640, 360) + bed.views())[:8]
        checked = relief = closed = behind = 0
        for cam in cams:
            frame = bed.render(cam, ("depth", "instance", "damage"))
            depth, instance = occ.render(cam)
            keep = ~np.isin(frame["damage"], (SPALL, REBAR))
            # elsewhere the same bits, but where a hole reaches a component's outline: there
            # the label pass sees through it, past the component, and the occlusion pass
            # the closed surface, nearer (a few pixels of a frame)
            differ = keep & ((depth != frame["depth"]) | (instance != frame["instance"]))
            assert differ.sum() <= 1e-3 * differ.size, differ.sum()
            label_z = frame["depth"][differ]
            assert ((depth[differ] > 0) & ((label_z == 0) | (depth[differ] < label_z))).all()
            # at relief pixels the closed surface of the same component, in front within a
            # spall's depth; or, where the relief shows through an opening or past the
            # component's outline, what lies behind it; rarely a neighbour's closed hole
            hole = ~keep & (frame["instance"] > 0)
            front = depth[hole] <= frame["depth"][hole] + 1e-6
            same = instance[hole] == frame["instance"][hole]
            near = frame["depth"][hole] - depth[hole] < 0.15
            checked += int(keep.sum())
            relief += int(hole.sum())
            closed += int((front & same & near).sum())
            behind += int((~front).sum())
        assert relief > 0 and checked > 5 * relief  # the views see spalls, mostly not
        assert closed > 0.7 * relief and closed + behind > 0.97 * relief, (closed, behind, relief)
        assert occ.triangles < sum(len(m.faces) for m in bed.scene.meshes)
    finally:
        occ.release()


def test_without_spalls_the_occlusion_pass_is_the_label_pass_bit_for_bit(renderer, small_building):
    from rastergen.cameras import Camera, look_at
    from rastergen.scene.building import scene_from_building

    scene = scene_from_building(small_building)
    occ = OcclusionPass.of_meshes(renderer, scene.meshes)
    try:
        lo, hi = small_building.bounds()
        centre = (lo + hi) / 2
        for offset in ((-14.0, -20.0, 9.0), (18.0, 6.0, 2.0), (3.0, -9.0, 1.0)):
            R, t = look_at(centre + np.array(offset), centre)
            cam = Camera.from_fov(640, 360, 60.0, R, t, near=0.5, far=200.0)
            frame = renderer.render(scene, cam, ("depth", "instance"))
            depth, instance = occ.render(cam)
            assert np.array_equal(depth, frame["depth"])
            assert np.array_equal(instance, frame["instance"])
            assert (instance > 0).mean() > 0.2
    finally:
        occ.release()


def test_only_one_scene_class_draws_that_class_alone(rastergen_testbed):
    from rastergen.labels import SceneClass
    from rastergen.render import RenderError

    bed = rastergen_testbed
    cam = bed.views()[0]
    full = bed.renderer.render(bed.scene, cam, ("scene", "depth", "instance"))
    alone = bed.renderer.render(
        bed.scene, cam, ("scene", "depth", "instance"), only_scene_class=SceneClass.BUILDING
    )
    assert (full["scene"] != SceneClass.BUILDING).any()  # the view sees the city
    assert set(np.unique(alone["scene"]).tolist()) <= {0, int(SceneClass.BUILDING)}
    # where the full frame sees the building, the building alone is the same
    b = full["scene"] == SceneClass.BUILDING
    assert np.array_equal(alone["depth"][b], full["depth"][b])
    assert np.array_equal(alone["instance"][b], full["instance"][b])
    with pytest.raises(RenderError, match="only_scene_class"):
        bed.renderer.render(bed.scene, cam, ("rgb",), only_scene_class=SceneClass.BUILDING)
