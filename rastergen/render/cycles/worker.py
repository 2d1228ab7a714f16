"""The Cycles worker: runs inside a Python that has Blender as a module (``bpy`` 4.5).

It imports nothing of rastergen (bpy 4.5 needs numpy < 2, rastergen's own environment
has numpy 2), only ``bpy`` and ``numpy``, and speaks JSON lines on stdin/stdout:

``{"cmd": "scene", "dir": D}``
    build the scene exported into ``D`` by ``rastergen.render.cycles.export``;
``{"cmd": "light", "dir": D}``
    replace the sky and the sun by those exported into ``D`` (``light.json``), keeping
    the meshes and materials: the next survey of the same scene;
``{"cmd": "render", "camera": {...}, "out": F, "samples": N, "denoise": b, "labels": b}``
    render: the beauty pass (linear radiance, N samples) and, with ``labels``, a second
    render with one sample per pixel through a 0.01-pixel box filter (the sample sits
    at the pixel centre) writing the label AOVs; every pass goes into ``F`` (.npz,
    image rows top first);
``{"cmd": "quit"}``.

Each reply is one JSON line: ``{"ok": true, ...}`` or ``{"ok": false, "error": ...}``.

The constants this worker shares with rastergen's shaders (DAMAGE label ids, the crack
fields' encoding and guards, the crack's albedo) are not spelt here: they come in the
scene JSON's ``constants`` (``rastergen.constants.worker_constants``), by the names of
the shaders' ``#define``s.
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
import traceback

import bpy
import mathutils
import numpy as np

AOVS = (  # name, type: the label passes (object attributes and texel lookups)
    ("rg_class", "VALUE"),
    ("rg_instance", "VALUE"),
    ("rg_state", "VALUE"),
    ("rg_scene", "VALUE"),
    ("rg_damage", "VALUE"),
    ("rg_hit", "VALUE"),
    ("rg_position", "COLOR"),
    ("rg_normal", "COLOR"),
)


def _reset() -> None:
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.render.film_transparent = False
    scene.view_settings.view_transform = "Standard"
    scene.view_settings.look = "None"
    scene.render.use_persistent_data = True
    layer = scene.view_layers[0]
    for name, kind in AOVS:
        aov = layer.aovs.add()
        aov.name, aov.type = name, kind


def _image(path: str, non_color: bool, closest: bool = False):
    img = bpy.data.images.load(path, check_existing=True)
    if non_color:
        img.colorspace_settings.name = "Non-Color"
    return img


def _material(spec: dict, folder: str, k: dict[str, float]):
    mat = bpy.data.materials.new(spec["name"])
    mat.use_nodes = True
    nt = mat.node_tree
    nodes, links = nt.nodes, nt.links
    bsdf = nodes["Principled BSDF"]
    base = spec["base_color"]
    bsdf.inputs["Base Color"].default_value = (*base[:3], 1.0)
    bsdf.inputs["Roughness"].default_value = spec["roughness"]
    bsdf.inputs["Metallic"].default_value = spec["metallic"]
    uv = nodes.new("ShaderNodeUVMap")
    uv.uv_map = "UV"
    maps = spec.get("maps", {})
    if "base" in maps:  # sRGB colour times the factor
        tex = nodes.new("ShaderNodeTexImage")
        tex.image = _image(os.path.join(folder, maps["base"]), non_color=False)
        links.new(uv.outputs["UV"], tex.inputs["Vector"])
        mix = nodes.new("ShaderNodeMix")
        mix.data_type, mix.blend_type = "RGBA", "MULTIPLY"
        mix.inputs["Factor"].default_value = 1.0
        links.new(tex.outputs["Color"], mix.inputs["A"])
        mix.inputs["B"].default_value = (*base[:3], 1.0)
        links.new(mix.outputs["Result"], bsdf.inputs["Base Color"])
    if "mr" in maps:  # glTF: G roughness, B metal, times the factors
        tex = nodes.new("ShaderNodeTexImage")
        tex.image = _image(os.path.join(folder, maps["mr"]), non_color=True)
        links.new(uv.outputs["UV"], tex.inputs["Vector"])
        sep = nodes.new("ShaderNodeSeparateColor")
        links.new(tex.outputs["Color"], sep.inputs["Color"])
        for channel, socket, factor in (
            ("Green", "Roughness", spec["roughness"]),
            ("Blue", "Metallic", spec["metallic"]),
        ):
            m = nodes.new("ShaderNodeMath")
            m.operation = "MULTIPLY"
            m.inputs[1].default_value = factor
            links.new(sep.outputs[channel], m.inputs[0])
            links.new(m.outputs["Value"], bsdf.inputs[socket])
    if "normal" in maps:  # tangent space, glTF (OpenGL) convention
        tex = nodes.new("ShaderNodeTexImage")
        tex.image = _image(os.path.join(folder, maps["normal"]), non_color=True)
        links.new(uv.outputs["UV"], tex.inputs["Vector"])
        nm = nodes.new("ShaderNodeNormalMap")
        nm.space, nm.uv_map = "TANGENT", "UV"
        links.new(tex.outputs["Color"], nm.inputs["Color"])
        links.new(nm.outputs["Normal"], bsdf.inputs["Normal"])
    crack = None
    if spec.get("crack"):
        crack, albedo, roughen = _crack(nodes, links, uv, spec["crack"], folder, k)
        # the crack's dark, depth-shaded, rough opening and its lips (as crack_look in
        # shaders/common/crack.glsl; the path tracer's pixel filter anti-aliases them)
        dark = nodes.new("ShaderNodeMix")
        dark.data_type, dark.blend_type = "RGBA", "MULTIPLY"
        dark.inputs["Factor"].default_value = 1.0
        source = bsdf.inputs["Base Color"].links
        if source:
            links.new(source[0].from_socket, dark.inputs["A"])
        else:
            dark.inputs["A"].default_value = bsdf.inputs["Base Color"].default_value
        grey = nodes.new("ShaderNodeCombineColor")
        for channel in ("Red", "Green", "Blue"):
            links.new(albedo, grey.inputs[channel])
        links.new(grey.outputs["Color"], dark.inputs["B"])
        links.new(dark.outputs["Result"], bsdf.inputs["Base Color"])
        rough = nodes.new("ShaderNodeMath")
        rough.operation = "MAXIMUM"
        source = bsdf.inputs["Roughness"].links
        if source:
            links.new(source[0].from_socket, rough.inputs[0])
        else:
            rough.inputs[0].default_value = bsdf.inputs["Roughness"].default_value
        links.new(roughen, rough.inputs[1])
        links.new(rough.outputs["Value"], bsdf.inputs["Roughness"])
    keep = _label_aovs(nodes, links, uv, spec, folder, k, crack)
    if keep is not None:  # spall and rebar texels are holes: the relief behind shows
        hole = nodes.new("ShaderNodeBsdfTransparent")
        mix = nodes.new("ShaderNodeMixShader")
        one_minus = nodes.new("ShaderNodeMath")
        one_minus.operation = "SUBTRACT"
        one_minus.inputs[0].default_value = 1.0
        links.new(keep, one_minus.inputs[1])
        links.new(one_minus.outputs["Value"], mix.inputs["Fac"])
        links.new(bsdf.outputs["BSDF"], mix.inputs[1])
        links.new(hole.outputs["BSDF"], mix.inputs[2])
        links.new(mix.outputs["Shader"], nodes["Material Output"].inputs["Surface"])
    if spec.get("alpha", 1.0) < 1.0:  # a net curtain: part of the room shows through
        bsdf.inputs["Alpha"].default_value = spec["alpha"]
    if spec.get("glass", 0.0) > 0.0:
        # a pane with its room behind (rastergen.render.windows): that share of it is
        # clear glass, the rest the pane's own dark, dirty surface. A pane is a thin slab:
        # light passes it unbent (two faces, no refraction, no total internal reflection
        # inside the room) and its front mirrors by Fresnel's reflectance of glass (IOR
        # 1.5) with a sharp lobe; a single refracting face (a Principled BSDF's
        # transmission) would bend the room behind and trap the daylight in it. Straight
        # through is a refraction of index 1 rather than a transparent BSDF: a surface of
        # its own, so the label AOVs stop at the pane instead of reaching the room
        clear_through = nodes.new("ShaderNodeBsdfRefraction")
        clear_through.inputs["Color"].default_value = (1.0, 1.0, 1.0, 1.0)
        clear_through.inputs["Roughness"].default_value = 0.0
        clear_through.inputs["IOR"].default_value = 1.0
        mirror = nodes.new("ShaderNodeBsdfGlossy")
        mirror.inputs["Color"].default_value = (1.0, 1.0, 1.0, 1.0)
        mirror.inputs["Roughness"].default_value = 0.0
        fresnel = nodes.new("ShaderNodeFresnel")
        fresnel.inputs["IOR"].default_value = 1.5
        geo = nodes.new("ShaderNodeNewGeometry")
        front = _math(nodes, links, "SUBTRACT", 1.0, geo.outputs["Backfacing"])
        reflect = _math(nodes, links, "MULTIPLY", fresnel.outputs["Fac"], front)
        clear = nodes.new("ShaderNodeMixShader")
        links.new(reflect, clear.inputs["Fac"])
        links.new(clear_through.outputs["BSDF"], clear.inputs[1])
        links.new(mirror.outputs["BSDF"], clear.inputs[2])
        surface = nodes["Material Output"].inputs["Surface"]
        own = surface.links[0].from_socket
        mix = nodes.new("ShaderNodeMixShader")
        mix.inputs["Fac"].default_value = spec["glass"]
        links.new(own, mix.inputs[1])
        links.new(clear.outputs["Shader"], mix.inputs[2])
        # the sun's shadow rays pass the glass (attenuated by what it lets through), as
        # thin panes do: the rooms get the sunlight that falls through the window
        through = nodes.new("ShaderNodeBsdfTransparent")
        through.inputs["Color"].default_value = (spec["glass"],) * 3 + (1.0,)
        path = nodes.new("ShaderNodeLightPath")
        shadow = nodes.new("ShaderNodeMixShader")
        links.new(path.outputs["Is Shadow Ray"], shadow.inputs["Fac"])
        links.new(mix.outputs["Shader"], shadow.inputs[1])
        links.new(through.outputs["BSDF"], shadow.inputs[2])
        links.new(shadow.outputs["Shader"], surface)
    if spec.get("one_sided"):
        # a room's surface is seen from inside the room only: from behind, it is not there
        surface = nodes["Material Output"].inputs["Surface"]
        own = surface.links[0].from_socket
        hole = nodes.new("ShaderNodeBsdfTransparent")
        geo = nodes.new("ShaderNodeNewGeometry")
        side = nodes.new("ShaderNodeMixShader")
        links.new(geo.outputs["Backfacing"], side.inputs["Fac"])
        links.new(own, side.inputs[1])
        links.new(hole.outputs["BSDF"], side.inputs[2])
        links.new(side.outputs["Shader"], surface)
    return mat


def _math(nodes, links, op: str, a, b=None, vector: bool = False):
    """A Math (or Vector Math) node ``a op b``; a and b: sockets or constants."""
    node = nodes.new("ShaderNodeVectorMath" if vector else "ShaderNodeMath")
    node.operation = op
    for k, x in enumerate((a, b)):
        if x is None:
            continue
        if isinstance(x, bpy.types.NodeSocket):
            links.new(x, node.inputs[k])
        else:
            node.inputs[k].default_value = x
    scalar = not vector or op in ("LENGTH", "DISTANCE", "DOT_PRODUCT")
    return node.outputs["Value"] if scalar else node.outputs["Vector"]


def _texel_cell(nodes, links, uv, size):
    """(the lower-left texel centre's index (vector socket), the fraction across the cell
    (SeparateXYZ node)) of the UV in a map of ``size`` texels: the cell of four texel
    centres that a bilinear interpolation reads, as the shaders find it."""
    st = _math(
        nodes,
        links,
        "SUBTRACT",
        _math(nodes, links, "MULTIPLY", uv.outputs["UV"], size, True),
        (0.5, 0.5, 0.0),
        True,
    )
    i0 = _math(nodes, links, "FLOOR", st, None, True)
    f = nodes.new("ShaderNodeSeparateXYZ")
    links.new(_math(nodes, links, "SUBTRACT", st, i0, True), f.inputs["Vector"])
    return i0, f


def _crack(nodes, links, uv, crack: dict, folder: str, k: dict[str, float]):
    """The crack test of ``shaders/common/crack.glsl`` (numpy twin:
    ``rastergen.materials.cracks.crack_at``) as nodes: (1 in a crack else 0, the albedo
    factor of the depth-shaded opening and its lips, the roughness they take)."""
    w, h = crack["size"]
    hw, reach = crack["half_width"], crack["range"]
    img = _image(os.path.join(folder, crack["map"]), non_color=True)

    def texel(at):  # (offset (texels), width factor) of the texel nearest ``at`` (UV)
        tex = nodes.new("ShaderNodeTexImage")
        tex.image, tex.interpolation, tex.extension = img, "Closest", "EXTEND"
        links.new(at, tex.inputs["Vector"])
        sep = nodes.new("ShaderNodeSeparateColor")
        links.new(tex.outputs["Color"], sep.inputs["Color"])

        def byte(channel):
            return _math(
                nodes, links, "ROUND", _math(nodes, links, "MULTIPLY", sep.outputs[channel], 255.0)
            )

        xyz = nodes.new("ShaderNodeCombineXYZ")
        for channel, axis in (("Red", "X"), ("Green", "Y")):
            centred = _math(nodes, links, "SUBTRACT", byte(channel), float(k["CRACK_ZERO"]))
            value = _math(nodes, links, "MULTIPLY", centred, reach / k["CRACK_STEPS"])
            links.new(value, xyz.inputs[axis])
        width = _math(nodes, links, "DIVIDE", byte("Blue"), float(k["CRACK_WIDTH_STEPS"]))
        return xyz.outputs["Vector"], width

    def offset(at):
        return texel(at)[0]

    size = (float(w), float(h), 1.0)
    i0, f = _texel_cell(nodes, links, uv, size)
    corners, widths, feet = {}, {}, []
    for dx in (0, 1):
        for dy in (0, 1):
            centre = _math(nodes, links, "ADD", i0, (dx + 0.5, dy + 0.5, 0.0), True)
            o, wf = texel(_math(nodes, links, "DIVIDE", centre, size, True))
            corners[dx, dy], widths[dx, dy] = o, wf
            feet.append(_math(nodes, links, "ADD", o, (float(dx), float(dy), 0.0), True))

    def lerp(a, b, t):
        m = nodes.new("ShaderNodeMix")
        m.data_type = "VECTOR"
        links.new(t, m.inputs["Factor"])
        links.new(a, m.inputs[4])
        links.new(b, m.inputs[5])
        return m.outputs[1]

    fx, fy = f.outputs["X"], f.outputs["Y"]
    o = lerp(lerp(corners[0, 0], corners[1, 0], fx), lerp(corners[0, 1], corners[1, 1], fx), fy)
    d = _math(nodes, links, "LENGTH", o, None, True)
    lengths = [_math(nodes, links, "LENGTH", c, None, True) for c in corners.values()]
    nearest = lengths[0]
    for x in lengths[1:]:
        nearest = _math(nodes, links, "MINIMUM", nearest, x)
    hi, lo = feet[0], feet[0]
    for x in feet[1:]:
        hi = _math(nodes, links, "MAXIMUM", hi, x, True)
        lo = _math(nodes, links, "MINIMUM", lo, x, True)
    spread = _math(
        nodes, links, "LENGTH", _math(nodes, links, "SUBTRACT", hi, lo, True), None, True
    )

    def mix(a, b, t):  # a + t (b - a), scalars
        return _math(
            nodes,
            links,
            "ADD",
            a,
            _math(nodes, links, "MULTIPLY", t, _math(nodes, links, "SUBTRACT", b, a)),
        )

    factor = mix(mix(widths[0, 0], widths[1, 0], fx), mix(widths[0, 1], widths[1, 1], fx), fy)
    local = _math(nodes, links, "MULTIPLY", factor, hw)  # the local half width (texels)
    near_texel = _math(nodes, links, "LENGTH", offset(uv.outputs["UV"]), None, True)
    slack = k["CORNER_SLACK"]
    one_line = _math(nodes, links, "LESS_THAN", spread, float(k["FOOT_SPREAD"]))
    reach_ok = _math(nodes, links, "LESS_THAN", near_texel, hw * k["CRACK_WIDTH_MAX"] + slack)
    tests = [
        _math(nodes, links, "LESS_THAN", d, local),
        _math(nodes, links, "LESS_THAN", nearest, _math(nodes, links, "ADD", local, slack)),
        one_line,
        reach_ok,
    ]
    inside = tests[0]
    for x in tests[1:]:
        inside = _math(nodes, links, "MULTIPLY", inside, x)
    # the opening: albedo CRACK_ALBEDO on the line, CRACK_ALBEDO_RIM at the rim
    r = _math(nodes, links, "MINIMUM", _math(nodes, links, "DIVIDE", d, local), 1.0)
    rim, deep = float(k["CRACK_ALBEDO_RIM"]), float(k["CRACK_ALBEDO"])
    depth = _math(
        nodes,
        links,
        "ADD",
        _math(nodes, links, "MULTIPLY", _math(nodes, links, "MULTIPLY", r, r), rim - deep),
        deep,
    )
    dark = _math(nodes, links, "MULTIPLY", inside, _math(nodes, links, "SUBTRACT", 1.0, depth))
    # the lips: CRACK_LIP x the local half width x its factor wide, lighter at the rim
    lip = _math(
        nodes,
        links,
        "MULTIPLY",
        local,
        _math(nodes, links, "MULTIPLY", factor, float(k["CRACK_LIP"])),
    )
    beyond = _math(nodes, links, "SUBTRACT", d, local)
    fade = _math(
        nodes,
        links,
        "SUBTRACT",
        1.0,
        _math(nodes, links, "DIVIDE", beyond, _math(nodes, links, "MAXIMUM", lip, 1e-6)),
    )
    chip = _math(nodes, links, "MAXIMUM", fade, 0.0)
    for x in (
        _math(nodes, links, "GREATER_THAN", beyond, 0.0),
        _math(
            nodes,
            links,
            "LESS_THAN",
            nearest,
            _math(nodes, links, "ADD", _math(nodes, links, "ADD", local, lip), slack),
        ),
        one_line,
    ):
        chip = _math(nodes, links, "MULTIPLY", chip, x)
    lighter = _math(
        nodes, links, "ADD", 1.0, _math(nodes, links, "MULTIPLY", chip, float(k["CRACK_LIP_LIGHT"]))
    )
    albedo = _math(nodes, links, "MULTIPLY", _math(nodes, links, "SUBTRACT", 1.0, dark), lighter)
    roughen = _math(nodes, links, "MAXIMUM", inside, _math(nodes, links, "MULTIPLY", chip, 0.5))
    return inside, albedo, roughen


def _spall_field(nodes, links, uv, field: dict, folder: str):
    """The spall field (its stored values, ``rastergen.constants`` SPALL_*) at the UV,
    interpolated bilinearly between the four nearest texel centres as
    ``shaders/common/cut.glsl`` does (each fetched, not filtered)."""
    w, h = field["size"]
    img = _image(os.path.join(folder, field["map"]), non_color=True)
    size = (float(w), float(h), 1.0)
    i0, f = _texel_cell(nodes, links, uv, size)
    values = {}
    for dx in (0, 1):
        for dy in (0, 1):
            centre = _math(nodes, links, "ADD", i0, (dx + 0.5, dy + 0.5, 0.0), True)
            tex = nodes.new("ShaderNodeTexImage")
            tex.image, tex.interpolation, tex.extension = img, "Closest", "EXTEND"
            links.new(_math(nodes, links, "DIVIDE", centre, size, True), tex.inputs["Vector"])
            byte = _math(nodes, links, "MULTIPLY", tex.outputs["Color"], 255.0)
            values[dx, dy] = _math(nodes, links, "ROUND", byte)

    def mix(a, b, t):  # a + t (b - a), scalars
        return _math(
            nodes,
            links,
            "ADD",
            a,
            _math(nodes, links, "MULTIPLY", t, _math(nodes, links, "SUBTRACT", b, a)),
        )

    fx, fy = f.outputs["X"], f.outputs["Y"]
    return mix(mix(values[0, 0], values[1, 0], fx), mix(values[0, 1], values[1, 1], fx), fy)


def _label_aovs(nodes, links, uv, spec: dict, folder: str, k: dict[str, float], crack=None):
    """AOV outputs of the labels; for a cut mesh every value is weighted by ``keep`` (0
    in a hole), because the surface behind the hole writes its own (AOVs add up along
    a camera ray through transparent surfaces). Returns the ``keep`` socket."""
    ids = None  # the DAMAGE id of the texel under the UV (closest: nearest texel)
    if spec.get("damage"):
        tex = nodes.new("ShaderNodeTexImage")
        tex.image = _image(os.path.join(folder, spec["damage"]), non_color=True)
        tex.interpolation, tex.extension = "Closest", "EXTEND"
        links.new(uv.outputs["UV"], tex.inputs["Vector"])
        scale = nodes.new("ShaderNodeMath")
        scale.operation = "MULTIPLY"
        scale.inputs[1].default_value = 255.0
        links.new(tex.outputs["Color"], scale.inputs[0])  # the red channel (grey image)
        ids = scale.outputs["Value"]
    keep = None
    spall, rebar = float(k["DAMAGE_SPALL"]), float(k["DAMAGE_REBAR"])
    if spec.get("cut") and ids is not None:
        # neither spall nor rebar: the texture's other ids (none, crack) are below both
        solid = nodes.new("ShaderNodeMath")
        solid.operation = "LESS_THAN"
        solid.inputs[1].default_value = min(spall, rebar) - 0.5
        links.new(ids, solid.inputs[0])
        keep = solid.outputs["Value"]
        if spec.get("spall_field"):
            # the spall field's outline below a texel (shaders/common/cut.glsl): a hole
            # where its bilinear interpolation exceeds SPALL_ZERO; a face that stays is
            # outside the outline, also on a spall texel: its ids there are none
            keep = _math(
                nodes,
                links,
                "LESS_THAN",
                _spall_field(nodes, links, uv, spec["spall_field"], folder),
                float(k["SPALL_ZERO"]) + 1e-4,
            )
            ids = _math(nodes, links, "MULTIPLY", ids, solid.outputs["Value"])

    def aov(name: str):
        node = nodes.new("ShaderNodeOutputAOV")
        node.aov_name = name
        if keep is None:
            return node.inputs["Value"], node.inputs["Color"]
        m = nodes.new("ShaderNodeMath")
        m.operation = "MULTIPLY"
        links.new(keep, m.inputs[1])
        links.new(m.outputs["Value"], node.inputs["Value"])
        v = nodes.new("ShaderNodeVectorMath")
        v.operation = "SCALE"
        links.new(keep, v.inputs["Scale"])
        links.new(v.outputs["Vector"], node.inputs["Color"])
        return m.inputs[0], v.inputs[0]

    for name, attr in (
        ("rg_class", "rg_class"),
        ("rg_instance", "rg_instance"),
        ("rg_state", "rg_state"),
        ("rg_scene", "rg_scene"),
    ):
        a = nodes.new("ShaderNodeAttribute")
        a.attribute_type, a.attribute_name = "OBJECT", attr
        links.new(a.outputs["Fac"], aov(name)[0])
    aov("rg_hit")[0].default_value = 1.0
    geo = nodes.new("ShaderNodeNewGeometry")
    links.new(geo.outputs["Position"], aov("rg_position")[1])
    links.new(geo.outputs["True Normal"], aov("rg_normal")[1])
    damage = aov("rg_damage")[0]
    if crack is not None:  # crack where the damage texture says nothing (id 0: labels.py)
        crack_id = _math(nodes, links, "MULTIPLY", crack, float(k["DAMAGE_CRACK"]))
        if ids is None:
            ids = crack_id
        else:
            none = _math(nodes, links, "LESS_THAN", ids, k["DAMAGE_NONE"] + 0.5)
            ids = _math(nodes, links, "ADD", ids, _math(nodes, links, "MULTIPLY", crack_id, none))
    if ids is not None:
        value = ids
        if spec.get("inside_spall"):  # a spall's relief: spall unless rebar
            is_rebar = nodes.new("ShaderNodeMath")
            is_rebar.operation = "COMPARE"
            is_rebar.inputs[1].default_value, is_rebar.inputs[2].default_value = rebar, 0.5
            links.new(value, is_rebar.inputs[0])
            plus = nodes.new("ShaderNodeMath")  # is_rebar * (rebar - spall) + spall
            plus.operation = "MULTIPLY_ADD"
            plus.inputs[1].default_value = rebar - spall
            plus.inputs[2].default_value = spall
            links.new(is_rebar.outputs["Value"], plus.inputs[0])
            value = plus.outputs["Value"]
        links.new(value, damage)
    return keep


def _mesh(spec: dict, data: dict, material) -> None:
    v = data[f"{spec['key']}_v"].astype(np.float32)
    f = data[f"{spec['key']}_f"].astype(np.int32)
    n = data[f"{spec['key']}_n"].astype(np.float32)
    uv = data[f"{spec['key']}_uv"].astype(np.float32)
    me = bpy.data.meshes.new(spec["name"])
    me.vertices.add(len(v))
    me.vertices.foreach_set("co", v.ravel())
    me.loops.add(f.size)
    me.loops.foreach_set("vertex_index", f.ravel())
    me.polygons.add(len(f))
    me.polygons.foreach_set("loop_start", np.arange(0, f.size, 3, dtype=np.int32))
    me.update()
    layer = me.uv_layers.new(name="UV")
    layer.data.foreach_set("uv", uv[f.ravel()].ravel())
    me.polygons.foreach_set("use_smooth", np.ones(len(f), bool))
    me.normals_split_custom_set_from_vertices(n)
    me.materials.append(material)
    obj = bpy.data.objects.new(spec["name"], me)
    for key in ("rg_class", "rg_instance", "rg_state", "rg_scene"):
        obj[key] = float(spec[key])
    obj.visible_shadow = bool(spec.get("casts_shadow", True))
    bpy.context.scene.collection.objects.link(obj)


def _world(folder: str, info: dict) -> None:
    """The sky (an environment image) and the sun of ``info``, replacing any before."""
    old = bpy.data.objects.get("sun")
    if old is not None:
        light = old.data
        bpy.data.objects.remove(old)
        bpy.data.lights.remove(light)
    for world in list(bpy.data.worlds):
        bpy.data.worlds.remove(world)
    for img in [i for i in bpy.data.images if i.get("rg_sky")]:
        bpy.data.images.remove(img)
    world = bpy.data.worlds.new("sky")
    bpy.context.scene.world = world
    world.use_nodes = True
    nodes, links = world.node_tree.nodes, world.node_tree.links
    img = bpy.data.images.load(os.path.join(folder, info["sky"]))
    img["rg_sky"] = True
    img.colorspace_settings.name = "Linear Rec.709"
    env = nodes.new("ShaderNodeTexEnvironment")
    env.image = img
    links.new(env.outputs["Color"], nodes["Background"].inputs["Color"])
    nodes["Background"].inputs["Strength"].default_value = 1.0
    sun = bpy.data.lights.new("sun", "SUN")
    radiance = np.asarray(info["sun_radiance"], float)
    sun.energy = float(radiance.max())
    sun.color = tuple(radiance / max(radiance.max(), 1e-9))
    sun.angle = np.radians(0.53)
    obj = bpy.data.objects.new("sun", sun)
    d = np.asarray(info["sun_direction"], float)
    d /= np.linalg.norm(d)
    # a sun light shines along its local -Z: rotate -Z onto -d
    obj.rotation_mode = "QUATERNION"
    obj.rotation_quaternion = _quat_from_z(d)
    bpy.context.scene.collection.objects.link(obj)


def _quat_from_z(d: np.ndarray):
    """Quaternion (w, x, y, z) turning +Z onto ``d``."""
    z = np.array([0.0, 0.0, 1.0])
    axis = np.cross(z, d)
    s = np.linalg.norm(axis)
    if s < 1e-9:
        return (1.0, 0.0, 0.0, 0.0) if d[2] > 0 else (0.0, 1.0, 0.0, 0.0)
    angle = np.arctan2(s, d @ z)
    axis /= s
    return (np.cos(angle / 2), *(axis * np.sin(angle / 2)))


def load_scene(folder: str) -> None:
    _reset()
    with open(os.path.join(folder, "scene.json")) as f:
        info = json.load(f)
    data = np.load(os.path.join(folder, "meshes.npz"))
    k = info["constants"]  # shared with rastergen (rastergen.constants)
    mats = {}
    for spec in info["meshes"]:
        key = spec["material_key"]
        if key not in mats:
            mats[key] = _material(spec["material"], folder, k)
        _mesh(spec, data, mats[key])
    _world(folder, info)


def load_light(folder: str) -> None:
    with open(os.path.join(folder, "light.json")) as f:
        _world(folder, json.load(f))


def _camera(cam: dict):
    scene = bpy.context.scene
    w, h = cam["width"], cam["height"]
    K = np.asarray(cam["K"], float)
    R = np.asarray(cam["R"], float)
    c = np.asarray(cam["center"], float)
    data = (
        bpy.data.cameras.new("camera")
        if "camera" not in bpy.data.cameras
        else bpy.data.cameras["camera"]
    )
    data.sensor_fit = "HORIZONTAL"
    data.sensor_width = 36.0
    data.lens = K[0, 0] * data.sensor_width / w
    # OpenCV: the top-left pixel's centre is (0, 0); Blender's window is centred
    data.shift_x = (w / 2 - K[0, 2] - 0.5) / w
    data.shift_y = (K[1, 2] + 0.5 - h / 2) / w
    data.clip_start, data.clip_end = cam["near"], cam["far"]
    scene.render.pixel_aspect_x = 1.0
    scene.render.pixel_aspect_y = K[0, 0] / K[1, 1]
    obj = bpy.data.objects.get("camera") or bpy.data.objects.new("camera", data)
    if obj.name not in scene.collection.objects:
        scene.collection.objects.link(obj)
    # Blender's camera looks along -Z with +Y up: OpenCV's axes with y and z flipped
    c2w = np.eye(4)
    c2w[:3, :3] = R.T @ np.diag([1.0, -1.0, -1.0])
    c2w[:3, 3] = c
    obj.matrix_world = mathutils.Matrix(c2w.tolist())
    scene.camera = obj
    scene.render.resolution_x, scene.render.resolution_y = w, h
    scene.render.resolution_percentage = 100


def _render(
    passes: list[tuple[str, str]], samples: int, filter_width: float, denoise: bool, tile: int
):
    """Render once; returns {pass: (H, W, 4) float32, row 0 at the top}."""
    scene = bpy.context.scene
    scene.cycles.use_auto_tile = True
    scene.cycles.tile_size = tile
    scene.cycles.samples = samples
    scene.cycles.use_adaptive_sampling = False
    scene.cycles.filter_width = filter_width
    scene.cycles.use_denoising = denoise
    scene.cycles.seed = 0
    scene.use_nodes = True
    tree = scene.node_tree
    for node in list(tree.nodes):
        tree.nodes.remove(node)
    layers = tree.nodes.new("CompositorNodeRLayers")
    out = tree.nodes.new("CompositorNodeOutputFile")
    folder = tempfile.mkdtemp(prefix="rg_cycles_")
    out.base_path = folder
    out.format.file_format = "OPEN_EXR"
    out.format.color_depth = "32"
    out.format.exr_codec = "NONE"
    out.format.color_management = "OVERRIDE"
    out.format.view_settings.view_transform = "Standard"
    out.file_slots.clear()
    for name, socket in passes:
        out.file_slots.new(name)
        tree.links.new(layers.outputs[socket], out.inputs[name])
    scene.frame_current = 1
    bpy.ops.render.render(write_still=False)
    result = {}
    for name, _ in passes:
        path = os.path.join(folder, f"{name}0001.exr")
        img = bpy.data.images.load(path)
        img.colorspace_settings.name = "Non-Color"
        w, h = img.size
        px = np.zeros(w * h * 4, np.float32)
        img.pixels.foreach_get(px)
        result[name] = px.reshape(h, w, 4)[::-1].copy()
        bpy.data.images.remove(img)
        os.remove(path)
    os.rmdir(folder)
    return result


def render(cmd: dict) -> dict:
    _camera(cmd["camera"])
    tile = int(cmd.get("tile_size", 2048))
    beauty = _render([("rgb", "Image")], cmd["samples"], 1.5, cmd["denoise"], tile)
    arrays = {"radiance": beauty["rgb"][..., :3]}
    if cmd.get("labels", True):
        names = [(n, n) for n, _ in AOVS]
        labels = _render(names, 1, 0.01, False, tile)
        for n, kind in AOVS:
            arrays[n] = labels[n][..., :3] if kind == "COLOR" else labels[n][..., 0]
    np.savez(cmd["out"], **arrays)
    return {"ok": True, "out": cmd["out"]}


def main() -> None:
    # Blender writes progress to stdout: the replies get the original stdout, and
    # everything else (Python and C) goes to stderr
    replies = os.fdopen(os.dup(1), "w")
    os.dup2(2, 1)
    sys.stdout = sys.stderr
    for line in sys.stdin:
        line = line.strip()
        if not line:
            continue
        reply: dict[str, object]
        try:
            cmd = json.loads(line)
            if cmd["cmd"] == "quit":
                reply = {"ok": True}
            elif cmd["cmd"] == "scene":
                load_scene(cmd["dir"])
                reply = {"ok": True}
            elif cmd["cmd"] == "light":
                load_light(cmd["dir"])
                reply = {"ok": True}
            elif cmd["cmd"] == "render":
                reply = render(cmd)
            else:
                reply = {"ok": False, "error": f"unknown command {cmd['cmd']!r}"}
        except Exception as err:  # the reply carries it to the parent process
            reply = {
                "ok": False,
                "error": f"{type(err).__name__}: {err}",
                "trace": traceback.format_exc(),
            }
        replies.write(json.dumps(reply) + "\n")
        replies.flush()
        if line and json.loads(line).get("cmd") == "quit":
            break


if __name__ == "__main__":
    main()
