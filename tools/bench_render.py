"""Benchmark: rastergen's raster backend against pyrender on the same geometry and camera.

Two scenes of the preset: ``plain`` (undamaged, per-class materials) and ``damaged``
(damaged at its peak drifts, every texture map; pyrender gets the same meshes, UVs,
base colour, normal and metallic-roughness maps and the same cameras). Per scene and
image size, median wall time per frame (after warm-up), read back to numpy:
  * rastergen: RGB (PBR, shadow map, sky) + every label pass + depth + normals;
  * rastergen, every pass but normals (what ``rastergen generate`` renders by default);
  * rastergen, RGB only;
  * pyrender 0.1.45 (EGL): RGB + depth, plus its segmentation pass (8-bit colour ids),
    the closest equivalent of rastergen's full output; RGB + depth alone; and RGB with
    its directional light's shadows (rastergen's RGB always has the sun's).
Each renderer runs in its own process (two EGL stacks in one process would fight over
the current context), one after the other, in this one command. Not a test.

    python tools/bench_render.py [--frames 20] [--preset corner-1] [--scene damaged]
    python tools/bench_render.py --sky-compare 7:0.5   # today's sky against a cloudy one

``--sky-compare TYPE:COVER`` times rastergen alone under the default sky (CIE type 12, no
clouds) and under CIE type TYPE with a cloud cover COVER, frame by frame in turn.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
SIZES = ((1920, 1080), (640, 360))
KINDS = ("plain", "damaged")


def _with_sky(scene, sky: str):
    """``scene`` under the sky ``TYPE:COVER`` (or unchanged for "default")."""
    if sky == "default":
        return scene
    from rastergen.core.scene import Scene
    from rastergen.core.sky import Sky

    cie_type, cover = sky.split(":")
    cloudy = Sky(cie_type=int(cie_type), cloud_cover=float(cover), cloud_offset=(17.3, 41.9))
    return Scene(scene.meshes, scene.sun, cloudy, scene.exposure)


def _cameras(bounds, width: int, height: int) -> list:
    from rastergen.cameras.from_spec import camera_from_options
    from rastergen.spec.render import RenderOptions

    cams = []
    for az in range(-80, 80, 10):  # a short orbit: every frame a new pose
        opts = RenderOptions.model_validate(
            {"width": width, "height": height, "camera": {"orbit": {"azimuth_deg": az}}}
        )
        cams.append(camera_from_options(opts, bounds))
    return cams


def setup_scene(preset: str, width: int, height: int, kind: str = "plain"):
    """The preset's scene and an orbit of cameras: ``plain``, the undamaged building on
    a ground plane with per-class materials; ``damaged``, the building damaged at its
    peak drifts with every texture (base colour, normal, metallic-roughness, damage
    labels, crack fields, reliefs, baked AO), on a ground plane (prepared-scene cache)."""
    from rastergen import pipeline
    from rastergen.geometry import build_building
    from rastergen.scene import scene_from_building
    from rastergen.spec import load_config

    path = ROOT / "configs" / "buildings" / f"{preset}.yaml"
    config = load_config(path)
    if kind == "plain":
        building = build_building(config.building_spec())
        return scene_from_building(building), _cameras(building.bounds(), width, height)
    from rastergen.store.cache import SceneCache

    run = pipeline.BuildingRun(config, base_dir=path.parent, cache=SceneCache(), in_city=False)
    return run.scene(), _cameras(run.building.bounds(), width, height)


def _median_ms(render, cams, frames: int) -> float:
    for cam in cams[:2]:
        render(cam)
    times = []
    for k in range(frames):
        t = time.perf_counter()
        render(cams[k % len(cams)])
        times.append((time.perf_counter() - t) * 1000)
    return statistics.median(times)


def run_rastergen(preset: str, frames: int, sky: str = "default", kinds=KINDS) -> dict:
    from rastergen.render.frame import PASSES
    from rastergen.render.raster import RasterRenderer

    out = {}
    with RasterRenderer() as r:
        for kind in kinds:
            for w, h in SIZES:
                scene, cams = setup_scene(preset, w, h, kind)
                scene = _with_sky(scene, sky)
                r.prepare(scene)
                out[f"{kind} {w}x{h} full"] = _median_ms(
                    lambda c, s=scene: r.render(s, c), cams, frames
                )
                out[f"{kind} {w}x{h} rgb"] = _median_ms(
                    lambda c, s=scene: r.render(s, c, ["rgb"]), cams, frames
                )
                kept = [p for p in PASSES if p != "normals"]  # what a dataset keeps
                out[f"{kind} {w}x{h} dataset"] = _median_ms(
                    lambda c, s=scene, kept=kept: r.render(s, c, kept), cams, frames
                )
            out[f"{kind} triangles"] = int(sum(len(m.faces) for m in scene.meshes))
            out[f"{kind} meshes"] = len(scene.meshes)
    return out


def _pyrender_material(m, textures: dict):
    """The pyrender material of scene mesh ``m``: its factors, and its base colour,
    normal and metallic-roughness maps as textures (one texture per distinct map)."""
    import pyrender

    mat = m.material

    def tex(image, channels: str):
        if image is None:
            return None
        key = id(image)
        if key not in textures:
            img = np.ascontiguousarray(image[..., : len(channels)])
            textures[key] = pyrender.Texture(source=img, source_channels=channels)
        return textures[key]

    return pyrender.MetallicRoughnessMaterial(
        baseColorFactor=mat.base_color if mat.base_color_map is None else (1.0, 1.0, 1.0, 1.0),
        roughnessFactor=mat.roughness if mat.metallic_roughness_map is None else 1.0,
        metallicFactor=mat.metallic if mat.metallic_roughness_map is None else 1.0,
        baseColorTexture=tex(mat.base_color_map, "RGB"),
        normalTexture=tex(mat.normal_map, "RGB"),
        metallicRoughnessTexture=tex(mat.metallic_roughness_map, "RGB"),
    )


def run_pyrender(preset: str, frames: int, kinds=KINDS) -> dict:
    import os

    os.environ["PYOPENGL_PLATFORM"] = "egl"

    setattr(np, "infty", np.inf)  # noqa: B010 - pyrender 0.1.45 uses the alias numpy 2 removed
    import pyrender

    out = {}
    for kind in kinds:
        for w, h in SIZES:
            scene_rg, cams = setup_scene(preset, w, h, kind)
            scene = pyrender.Scene(ambient_light=(0.3, 0.3, 0.3), bg_color=(0.5, 0.6, 0.8, 1.0))
            seg, textures = {}, {}
            for m in scene_rg.meshes:  # the same meshes, one pyrender mesh each
                prim = pyrender.Primitive(
                    positions=m.vertices,
                    normals=m.normals,
                    texcoord_0=m.uvs,
                    indices=m.faces,
                    material=_pyrender_material(m, textures),
                )
                node = scene.add(pyrender.Mesh([prim]))
                seg[node] = ((m.instance_id * 37) % 256, (m.instance_id * 91) % 256, 1)
            light = scene.add(pyrender.DirectionalLight(color=np.ones(3), intensity=3.0))
            z = -scene_rg.sun.unit()  # the light travels from the sun, towards the ground
            x = np.cross([0.0, 0.0, 1.0], z) if abs(z[2]) < 0.99 else np.array([1.0, 0, 0])
            x /= np.linalg.norm(x)
            pose = np.eye(4)
            pose[:3, :3] = np.stack([x, np.cross(-z, x), -z], 1)  # pyrender: light along -z
            scene.set_pose(light, pose)
            renderer = pyrender.OffscreenRenderer(w, h)
            cam0 = cams[0]
            K = cam0.K
            pcam = pyrender.IntrinsicsCamera(
                K[0, 0], K[1, 1], K[0, 2], K[1, 2], cam0.near, cam0.far
            )
            cam_node = scene.add(pcam)
            cv_to_gl = np.diag([1.0, -1.0, -1.0, 1.0])

            def render(
                cam,
                mode,
                scene=scene,
                renderer=renderer,
                cam_node=cam_node,
                seg=seg,
                cv_to_gl=cv_to_gl,
            ):
                scene.set_pose(cam_node, np.linalg.inv(cam.view_matrix()) @ cv_to_gl)
                flags = pyrender.RenderFlags.SHADOWS_DIRECTIONAL if mode == "shadows" else 0
                rgb, depth = renderer.render(scene, flags)
                if mode == "full":
                    renderer.render(scene, pyrender.RenderFlags.SEG, seg)
                return rgb, depth

            for mode in ("full", "rgb", "shadows"):
                out[f"{kind} {w}x{h} {mode}"] = _median_ms(
                    lambda c, f=render, mode=mode: f(c, mode), cams, frames
                )
            out[f"{kind} textures"] = len(textures)
            renderer.delete()
    return out


def run_sky_pair(preset: str, frames: int, sky: str) -> dict:
    """rastergen under the default sky and under ``sky``, interleaved frame by frame in
    one process (so that load on the machine hits both alike)."""
    import numpy as np

    from rastergen.cameras import Camera, look_at
    from rastergen.render.frame import PASSES
    from rastergen.render.raster import RasterRenderer

    def pair(r, base, other, cams, passes) -> list[float]:
        for s in (base, other):  # warm-up: programs, SH, shadow map
            r.render(s, cams[0], passes)
        times: dict[int, list[float]] = {0: [], 1: []}
        for k in range(frames):
            for i, s in enumerate((base, other)):
                t = time.perf_counter()
                r.render(s, cams[k % len(cams)], passes)
                times[i].append((time.perf_counter() - t) * 1000)
        return [statistics.median(times[0]), statistics.median(times[1])]

    out = {}
    with RasterRenderer() as r:
        for w, h in SIZES:
            base, cams = setup_scene(preset, w, h)
            other = _with_sky(base, sky)
            for key, passes in (("full", list(PASSES)), ("rgb", ["rgb"])):
                out[f"{w}x{h} {key}"] = pair(r, base, other, cams, passes)
        # a ground view up past the building, mostly sky: the worst case of a per-pixel sky
        base, cams = setup_scene(preset, *SIZES[0])
        lo, hi = base.bounds(casters_only=True)
        centre = (lo + hi) / 2
        R, t = look_at(centre + np.array((20.0, 16.0, -3.0)), centre + np.array((0, 0, 14.0)))
        up = Camera.from_fov(*SIZES[0], 70.0, R, t, near=0.5, far=500.0)
        out["up rgb"] = pair(r, base, _with_sky(base, sky), [up], ["rgb"])
        frame = r.render(base, up, ["component_class"])
        out["up sky share"] = float((frame["component_class"] == 0).mean())
    return out


def _sky_compare(args) -> None:
    """rastergen under the default sky and under ``args.sky_compare``, interleaved."""
    cmd = [sys.executable, __file__, "--worker", "sky-pair", "--frames", str(args.frames)]
    cmd += ["--preset", args.preset, "--sky", args.sky_compare]
    proc = subprocess.run(cmd, capture_output=True, text=True, check=True)
    res = json.loads(proc.stdout.strip().splitlines()[-1])
    print(f"preset {args.preset}, median of {args.frames} frames each, interleaved, ms/frame\n")
    other = f"sky {args.sky_compare}"
    head = f"{'size':<11}{'output':<10}{'default sky':>13}{other:>13}{'ratio':>8}"
    print(head)
    print("-" * len(head))
    for w, h in SIZES:
        for key in ("full", "rgb"):
            a, b = res[f"{w}x{h} {key}"]
            print(f"{f'{w}x{h}':<11}{key:<10}{a:>13.1f}{b:>13.1f}{b / a:>7.2f}x")
    a, b = res["up rgb"]
    w, h = SIZES[0]
    print(f"{f'{w}x{h}':<11}{'rgb, up':<10}{a:>13.1f}{b:>13.1f}{b / a:>7.2f}x")
    print(f"\n'up': a ground view past the building, {res['up sky share']:.0%} of it sky")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=20)
    parser.add_argument("--preset", default="corner-1")
    parser.add_argument("--sky-compare", metavar="TYPE:COVER", help="see the docstring")
    parser.add_argument("--sky", default="default", help=argparse.SUPPRESS)
    parser.add_argument(
        "--worker", choices=["rastergen", "pyrender", "sky-pair"], help=argparse.SUPPRESS
    )
    parser.add_argument("--scene", choices=[*KINDS, "both"], default="both")
    args = parser.parse_args()
    kinds = KINDS if args.scene == "both" else (args.scene,)
    if args.worker:
        if args.worker == "rastergen":
            print(json.dumps(run_rastergen(args.preset, args.frames, args.sky, kinds)))
        elif args.worker == "sky-pair":
            print(json.dumps(run_sky_pair(args.preset, args.frames, args.sky)))
        else:
            print(json.dumps(run_pyrender(args.preset, args.frames, kinds)))
        return
    if args.sky_compare:
        _sky_compare(args)
        return
    kinds = KINDS if args.scene == "both" else (args.scene,)
    results = {}
    for worker in ("rastergen", "pyrender"):
        cmd = [sys.executable, __file__, "--worker", worker, "--frames", str(args.frames)]
        cmd += ["--preset", args.preset, "--scene", args.scene]
        proc = subprocess.run(cmd, capture_output=True, text=True, check=True)
        results[worker] = json.loads(proc.stdout.strip().splitlines()[-1])
    rg, pr = results["rastergen"], results["pyrender"]
    print(f"preset {args.preset}, median of {args.frames} frames, ms per frame read back to numpy")
    rows = (
        ("full", "full", "RGB + all labels + depth (+seg)"),
        ("dataset", "full", "the same, no normals (a dataset's)"),
        ("rgb", "rgb", "RGB (+depth)"),
        ("rgb", "shadows", "RGB (pyrender with sun shadows)"),
    )
    for kind in kinds:
        print(
            f"\n{kind}: {rg[f'{kind} triangles']} triangles in {rg[f'{kind} meshes']} meshes, "
            f"{pr[f'{kind} textures']} distinct texture maps"
        )
        head = f"{'size':<11}{'output':<34}{'rastergen':>10}{'pyrender':>10}{'speed-up':>10}"
        print(head)
        print("-" * len(head))
        for w, h in SIZES:
            for ours, theirs, label in rows:
                a, b = rg[f"{kind} {w}x{h} {ours}"], pr[f"{kind} {w}x{h} {theirs}"]
                print(f"{f'{w}x{h}':<11}{label:<34}{a:>10.1f}{b:>10.1f}{b / a:>9.1f}x")
    print(
        "\ntargets (damaged, every pass): 1080p <= 150 ms, 640x360 <= 30 ms, >= 5x pyrender "
        "at 1080p"
    )
    print(
        "pyrender 'full' = RGB + depth + its segmentation pass, no shadows; rastergen "
        "'full' = RGB with sun shadows, component class, paper component, instance, damage "
        "state, damage, depth, normals"
    )


if __name__ == "__main__":
    main()
