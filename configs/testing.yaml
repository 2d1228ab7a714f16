# The pytest plugin's testbed (rastergen.testing): a small damaged building in its
# city block, coarse everywhere so that a user's CI prepares it in seconds and then
# opens it from the scene cache. Damage follows the same physics as every other config:
# a short stochastic ground motion strong enough to crack and spall the ground story.
seed: 7
building:
  name: testbed
  stories: 2
  story_heights: 3.0
  bays_x: 2
  bay_widths_x: 4.0
  bays_y: 1
  bay_widths_y: 4.0
  finish: {frame_paint: "#b9b4aa"}
structure:
  ground_motion:
    source: stochastic
    pga_g: 0.8
    stochastic: {duration_s: 4.0, dt_s: 0.02, rise_s: 0.5, strong_s: 2.0}
  local: {mesh_m: 0.5, step_mm: 4.0, grid: 32}
damage:
  texel_mm: 12.0
geometry:
  texel_mm: 12.0
render:
  width: 320
  height: 240
  ambient_occlusion_directions: 64  # a coarse bake: seconds, not tens of them
  camera: {hfov_deg: 60, far: 500}
dataset:
  surveys:
    - plan: {kind: uav_survey, rings: 1, views_per_ring: 6, standoff_m: 8}
