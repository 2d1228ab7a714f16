# Archetype 3: a wide 3-story commercial frame: tall ground story with shop fronts,
# ribbon windows above, a tall parapet, no balconies.
name: commercial
description: wide 3-story commercial frame with shop fronts and ribbon windows
parameters:
  stories: 3
  story_heights:
    - {uniform: [4.0, 4.5], step: 0.05}
    - {uniform: [3.2, 3.5], step: 0.05}
    - {uniform: [3.2, 3.5], step: 0.05}
  bays_x: {integers: [5, 6]}
  bay_widths_x: {uniform: [4.6, 5.4], step: 0.05, per: bay_x}
  bays_y: {integers: [2, 3]}
  bay_widths_y: {uniform: [4.6, 5.4], step: 0.05, per: bay_y}
  column:
    width_x: {uniform: [0.4, 0.5], step: 0.05}
    width_y: {uniform: [0.4, 0.5], step: 0.05}
  beam:
    width: {choice: [0.3, 0.35]}
    depth: {uniform: [0.55, 0.65], step: 0.05}
  slab_thickness: {choice: [0.12, 0.15]}
  infill:
    thickness: 0.15
    brick: {length: {choice: [0.24, 0.29]}, height: {choice: [0.06, 0.07]}, width: 0.14, mortar: 0.012}
  openings:
    south: &front
      typical: {kind: window, width: {uniform: [2.6, 3.4], step: 0.1}, height: {uniform: [1.3, 1.6], step: 0.05}, sill: {uniform: [0.9, 1.0], step: 0.05}}
      ground: {kind: window, width: {uniform: [2.8, 3.6], step: 0.1}, height: {uniform: [2.4, 2.8], step: 0.05}, sill: {uniform: [0.3, 0.5], step: 0.05}}
      overrides:
        - {story: 1, bay: 1, kind: door, width: 1.8, height: 2.6, sill: 0.0}
    north: *front
    east:
      typical: {kind: window, width: {uniform: [2.0, 3.0], step: 0.1}, height: 1.4, sill: 1.0}
    west:
      typical: {kind: window, width: {uniform: [2.0, 3.0], step: 0.1}, height: 1.4, sill: 1.0}
  parapet: {height: {uniform: [1.0, 1.4], step: 0.05}, thickness: 0.2}
  finish:
    paint: {choice: ["#f0ebe0", "#d9d4c7", "#c7b299", "#a9b8c2"]}
    frame_paint: {choice: [null, "#f0ebe0", "#6e6e6a"]}
    concrete: {choice: ["#a19d96", "#b0aba2"]}
    window_frame: {choice: ["#3c3c3c", "#b8b8b8", "#2b3a4a"]}
