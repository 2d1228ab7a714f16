"""Procedural PBR materials and damage appearance (stage ``materials``); see DESIGN.md."""
