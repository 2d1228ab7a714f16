"""The bottom layer: renderer-neutral data that every stage shares.

``scene`` (Scene, SceneMesh, Material, CrackMap), ``sky`` (Sun, Sky and the analytic
sky model), ``primitives`` (box, tube, cylinder, ellipsoid) and ``colour`` (the sRGB
transfer function). With the top-level ``labels``, ``seeding``, ``tolerances``,
``constants``, ``errors``, ``progress`` and ``resources`` modules it forms the layer that
imports no pipeline stage (checked by import-linter, ``pyproject.toml``).
"""
