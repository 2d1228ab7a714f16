"""Compressed surface maps (opt-in): labels stay exact, the image changes by little,
and every variant the renderer accepts runs on llvmpipe."""

from __future__ import annotations

import numpy as np
import pytest

from rastergen.render import RasterRenderer, RenderError

pytestmark = pytest.mark.gl


@pytest.mark.parametrize("variant", ["s3tc", "etc2", "astc"])
def test_a_compressed_surface_map_keeps_the_labels_exact(rastergen_testbed, variant):
    scene = rastergen_testbed.scene
    cams = rastergen_testbed.cameras(2)
    ref = [rastergen_testbed.render(c) for c in cams]
    ao = rastergen_testbed.renderer.ambient_occlusion  # the testbed renders as generate does
    with RasterRenderer(surface_compression=variant, ambient_occlusion=ao) as r:
        got = [r.render(scene, c, tuple(ref[0].arrays)) for c in cams]
    for a, b in zip(got, ref, strict=True):
        for name in ("component", "instance", "damage_state", "damage", "depth"):
            assert np.array_equal(a[name], b[name]), name
        diff = np.abs(a["rgb"].astype(int) - b["rgb"]).max(-1)
        assert diff.mean() < 3 and np.mean(diff <= 16) > 0.97  # lossy normals, roughness
    assert any(not np.array_equal(a["rgb"], b["rgb"]) for a, b in zip(got, ref, strict=True))


def test_an_unknown_compression_is_refused_naming_the_choices():
    with pytest.raises(RenderError, match="surface_compression: 'dxt9'; allowed: 'none'"):
        RasterRenderer(surface_compression="dxt9")
