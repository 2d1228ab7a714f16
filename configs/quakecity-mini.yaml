# QuakeCity in minutes: all twelve buildings and configs/quakecity.yaml's ground
# motions (records and PGAs drawn per building, the DS3 >= 10 % damage target, here in
# 2x steps of PGA), with coarse FE panels and textures, no ambient-occlusion bake, and
# about ten 640x360 frames per building: two UAV rings of five views (views that a
# neighbour blocks are dropped) and, on B12 (the test split), four ground photos more.
#   rastergen generate configs/quakecity-mini.yaml --out out/quakecity-mini
seed: 2023
structure:
  ground_motion:
    draw:
      pga_g: [0.1667, 0.25]
      records:
        - {record_set: farfield, record: 15}
        - {record_set: farfield, record: 1}
        - {record_set: farfield, record: 3}
        - {record_set: nearfield_pulse, record: 6}
        - {record_set: nearfield_pulse, record: 9}
        - {record_set: nearfield_pulse, record: 14}
    target: {state: 3, share: 0.10, max_pga_g: 1.0, step: 2.0}
  local: {mesh_m: 0.5, step_mm: 8.0, grid: 16}
damage:
  texel_mm: 30.0
geometry:
  texel_mm: 30.0
render:
  width: 640
  height: 360
  ambient_occlusion: false
  camera: {sensor: dji_phantom3, far: 2000}
scene:
  lighting: {overcast_probability: 0.3}
dataset:
  buildings: [commercial-1, commercial-2, commercial-3, commercial-4,
              corner-1, corner-2, corner-3, corner-4,
              narrow-1, narrow-2, narrow-3, narrow-4]
  surveys:
    - plan: {kind: uav_survey, rings: 2, views_per_ring: 5, standoff_m: 12}
    - plan: {kind: ground, views: 4}
      buildings: [11]
  split: {test_buildings: [11]}
