# The shape of the paper's Table 7: one damaged building (QuakeCity's B12, the
# narrow-4 preset, under QuakeCity's motions and damage target) photographed two ways,
# by a UAV survey and from the ground, so that an evaluation breaks its scores down by
# acquisition strategy (`kind`: uav_survey against ground).
#   rastergen generate configs/table7.yaml --out out/table7
#   rastergen baseline out/table7 --out out/table7-baseline      (or your model's PNGs)
#   rastergen evaluate out/table7 out/table7-baseline            (report: by kind)
seed: 2023
structure:
  ground_motion:
    draw:
      pga_g: [0.1667, 0.25]
      records:
        - {record_set: farfield, record: 15}         # Manjil 1990, Abbar
        - {record_set: nearfield_pulse, record: 9}   # Northridge 1994, Rinaldi
    target: {state: 3, share: 0.10, max_pga_g: 1.0}
damage:
  texel_mm: 8.0
render:
  width: 960
  height: 540
  camera: {sensor: dji_phantom3, far: 2000}
dataset:
  buildings: [narrow-4]
  surveys:
    - plan: {kind: uav_survey, rings: 2, views_per_ring: 24, standoff_m: 12}
    - plan: {kind: ground, views: 24}
  split: {test_buildings: [0]}
