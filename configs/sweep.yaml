# The README's sweep: facade passes of the quickstart building (the same building,
# ground motion, damage and seed as configs/quickstart.yaml, so both open one prepared
# scene), scored by coverage at 1.5 mm/px, crack recall, flight time and blur:
#   rastergen sweep configs/sweep.yaml --out out/sweep
# 48 plans: standoff x overlap x camera x image size x speed. About a minute on 2 cores
# once the scene is prepared (the first run prepares it: about 25 s more).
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
  width: 1920
  height: 1080
  camera: {sensor: dji_phantom3, far: 2000}
sweep:
  plan: {kind: facade_pass, facades: [south, east], standoff_m: 4.0, overlap: 0.7}
  axes:
    standoff_m: [2.5, 4.0, 6.0]
    overlap: [0.6, 0.8]
    sensor: [dji_phantom3, nikon_d3300]
    image_size: [[1920, 1080], [4000, 3000]]
    speed_m_s: [1.5, 3.0]
  flight: {exposure_s: 0.002, min_photo_interval_s: 2.0}
  targets: {gsd_mm: 1.5, max_incidence_deg: 30, views_per_point: 2, detect_px: 2,
            measure_px: 3, blur_px: 1.0}
  top: 6
