# The README's default run: one small damaged building in its city block, a short UAV
# survey and a few ground views at 640x360, and a close-up pass over the most damaged
# corner of the south facade's ground story, near enough (0.6 mm/px) that its 2-3 mm
# cracks are over 3 px wide. At 0.45 g (the Manjil record scaled) the building has
# components in DS0, DS1, DS2 and DS3. Cold (no panel cache) in a few minutes on
# 2 cores:  rastergen generate configs/quickstart.yaml --out out/quickstart
seed: 1
building:
  name: quickstart
  stories: 3
  story_heights: 3.0
  bays_x: 3
  bay_widths_x: 4.0
  bays_y: 2
  bay_widths_y: 4.0
  finish: {frame_paint: "#b9b4aa"}
structure:
  ground_motion: {pga_g: 0.45}
  local: {mesh_m: 0.25, step_mm: 1.0, grid: 64}
damage:
  texel_mm: 5.0
render:
  width: 640
  height: 360
  camera: {sensor: dji_phantom3, far: 2000}
dataset:
  surveys:
    - plan: {kind: uav_survey, rings: 3, views_per_ring: 8, standoff_m: 10}
    - plan: {kind: ground, views: 6}
    - plan: {kind: facade_pass, name: closeup, facades: [south], standoff_m: 1.8,
             min_standoff_m: 1.5, span_m: [9.5, 12.35], z_min_m: 0.8, z_max_m: 2.4,
             overlap: 0.2}
      camera: {sensor: nikon_d3300, focal_mm: 55, far: 2000}
      size: [1280, 720]
