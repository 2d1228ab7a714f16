# Archetype 2: a narrow 5-story infill building between two neighbours: blank party
# walls east and west, windows front and back, sometimes balconies on the front.
name: narrow
description: narrow 5-story infill building with party walls on both sides
parameters:
  stories: 5
  story_heights:
    - {uniform: [3.0, 3.4], step: 0.05}
    - {uniform: [2.65, 2.85], step: 0.05}
    - {uniform: [2.65, 2.85], step: 0.05}
    - {uniform: [2.65, 2.85], step: 0.05}
    - {uniform: [2.65, 2.85], step: 0.05}
  bays_x: 2
  bay_widths_x: {uniform: [3.2, 3.8], step: 0.05, per: bay_x}
  bays_y: {integers: [3, 4]}
  bay_widths_y: {uniform: [3.6, 4.4], step: 0.05, per: bay_y}
  column:
    width_x: {choice: [0.3, 0.35]}
    width_y: {choice: [0.3, 0.35, 0.4]}
  beam:
    width: 0.25
    depth: {uniform: [0.4, 0.5], step: 0.05}
  slab_thickness: 0.1
  infill:
    thickness: {choice: [0.12, 0.14]}
    brick: {length: 0.24, height: 0.06, width: 0.12, mortar: 0.01}
  openings:
    south:
      typical: {kind: window, width: {uniform: [1.0, 1.6], step: 0.05}, height: {uniform: [1.1, 1.4], step: 0.05}, sill: {uniform: [0.8, 1.0], step: 0.05}}
      ground: {kind: door, width: {uniform: [1.0, 1.4], step: 0.05}, height: {uniform: [2.1, 2.3], step: 0.05}, sill: 0.0}
    north:
      typical: {kind: window, width: {uniform: [0.8, 1.2], step: 0.05}, height: 1.1, sill: 1.0}
    east: {typical: {kind: none}}
    west: {typical: {kind: none}}
  balconies:
    choice:
      - []
      - - facade: south
          stories: [2, 3, 4, 5]
          depth: {uniform: [0.6, 0.9], step: 0.05}
          railing: {kind: {choice: [bars, solid]}, height: 1.0}
  parapet: {height: {uniform: [0.6, 1.0], step: 0.05}, thickness: 0.12}
  finish:
    paint: {choice: ["#e9e2cf", "#d7a98c", "#b8c6cc", "#e0c77a", "#c9c9c0"]}
    plaster: {choice: ["#c9c2b5", "#bcb4a4"]}
    frame_paint: {choice: [null, "#e9e2cf"]}
    brick: {choice: ["#a4553a", "#9c5f47"]}
