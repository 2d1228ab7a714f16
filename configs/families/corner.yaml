# Archetype 1: a 4-story corner building with balconies on its two street facades,
# shops on the ground floor and party walls to the neighbours on the other two sides.
# Loosely after the corner buildings damaged in Mexico City in 2017 (paper, Figure 12).
name: corner
description: 4-story corner building, balconies on the south and east street facades
parameters:
  stories: 4
  story_heights:
    - {uniform: [3.4, 3.8], step: 0.05}
    - {uniform: [2.75, 2.95], step: 0.05}
    - {uniform: [2.75, 2.95], step: 0.05}
    - {uniform: [2.75, 2.95], step: 0.05}
  bays_x: 3
  bay_widths_x: {uniform: [3.6, 4.6], step: 0.05, per: bay_x}
  bays_y: 3
  bay_widths_y: {uniform: [3.6, 4.4], step: 0.05, per: bay_y}
  column:
    width_x: {uniform: [0.35, 0.45], step: 0.05}
    width_y: {uniform: [0.35, 0.45], step: 0.05}
  beam:
    width: {choice: [0.25, 0.3]}
    depth: {uniform: [0.45, 0.55], step: 0.05}
  slab_thickness: {choice: [0.1, 0.12]}
  infill:
    thickness: {choice: [0.14, 0.15]}
    brick:
      length: {choice: [0.24, 0.25]}
      height: {choice: [0.06, 0.07]}
      width: 0.12
      mortar: 0.01
  openings:
    south: &street
      typical: {kind: door, width: {uniform: [0.9, 1.3], step: 0.05}, height: {uniform: [2.0, 2.1], step: 0.05}, sill: 0.0}
      ground: {kind: door, width: {uniform: [1.8, 2.6], step: 0.1}, height: {uniform: [2.4, 2.7], step: 0.05}, sill: 0.0}
    east: *street
    north:
      typical: {kind: none}
    west:
      typical: {kind: window, width: {uniform: [0.8, 1.0], step: 0.05}, height: 1.0, sill: 1.1}
      ground: {kind: none}
  balconies:
    - facade: south
      stories: [2, 3, 4]
      depth: {uniform: [0.9, 1.3], step: 0.05}
      railing: {kind: {choice: [bars, solid]}, height: {uniform: [0.95, 1.05], step: 0.05}}
    - facade: east
      stories: [2, 3, 4]
      depth: {uniform: [0.9, 1.3], step: 0.05}
      railing: {kind: {choice: [bars, solid]}, height: {uniform: [0.95, 1.05], step: 0.05}}
  parapet: {height: {uniform: [0.8, 1.1], step: 0.05}, thickness: 0.15}
  finish:
    paint: {choice: ["#d8c8a8", "#c96f4a", "#e3d9c2", "#9fb3a0", "#d9b26f"]}
    frame_paint: {choice: [null, "#efe9dc", "#8c8c88"]}
    concrete: {choice: ["#a19d96", "#9a958b", "#aaa59c"]}
    brick: {choice: ["#a4553a", "#b06a48", "#8e4a33"]}
