# The README's default run: one small damaged building in its city block, a short UAV
# survey and a few ground views at 640x360. Cold (no panel cache) in a few minutes on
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
