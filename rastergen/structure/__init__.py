"""Structural analysis (stage ``structure``): OpenSeesPy global and local FE models.

spec -> ``StructuralResponse`` (story drifts, per-component damage fields); see DESIGN.md.
"""
