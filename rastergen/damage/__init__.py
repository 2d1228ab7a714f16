"""Damage model (stage ``damage``): damage states and crack / spall / rebar masks.

response + rng -> ``DamageMaps`` per component; see DESIGN.md.
"""
