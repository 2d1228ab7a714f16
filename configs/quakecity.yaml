# A QuakeCity-like dataset (the paper's section 4.1): twelve damaged buildings, each
# in its own city block. Eleven are surveyed by UAV (four rings of 84 views covering
# the whole height): the train split, 11 x 336 = 3,696 frames. The twelfth (B12) is the
# test split: the same UAV survey, a closer one and 332 ground photos, 1,004 frames,
# like the paper's 3,684 / 1,004 (4,688 images at 1920x1080).
#
# Each building gets its own ground motion: a record drawn from far-field and
# near-field pulse records of FEMA P695 (stand-ins for the paper's near-fault Tabas
# 1978 record) and a PGA drawn over the paper's g/6 to g/4. The damage target then
# raises a building's PGA (by 1.25x steps, at most 1 g) until DS3 holds at least 10 %
# of its walls, columns and beams, so that every damage state is in the data, as in
# the paper's (its Table 7 scores DS3). dataset stats: stats.json and report.md.
#   rastergen generate configs/quakecity.yaml --out out/quakecity --resume   (hours)
#   ... --ray   (a local Ray instance), --ray HEAD:6379 (a cluster: docs/cluster.md)
seed: 2023
structure:
  ground_motion:
    draw:
      pga_g: [0.1667, 0.25]
      records:
        - {record_set: farfield, record: 15}         # Manjil 1990, Abbar
        - {record_set: farfield, record: 1}          # Northridge 1994, Beverly Hills
        - {record_set: farfield, record: 3}          # Duzce 1999, Bolu
        - {record_set: nearfield_pulse, record: 6}   # Erzincan 1992
        - {record_set: nearfield_pulse, record: 9}   # Northridge 1994, Rinaldi
        - {record_set: nearfield_pulse, record: 14}  # Duzce 1999, Duzce
    target: {state: 3, share: 0.10, max_pga_g: 1.0}
damage:
  texel_mm: 5.0
render:
  width: 1920
  height: 1080
  camera: {sensor: dji_phantom3, far: 2000}
scene:
  lighting: {overcast_probability: 0.3}
dataset:
  buildings: [commercial-1, commercial-2, commercial-3, commercial-4,
              corner-1, corner-2, corner-3, corner-4,
              narrow-1, narrow-2, narrow-3, narrow-4]
  surveys:
    - plan: {kind: uav_survey, rings: 4, views_per_ring: 84, standoff_m: 12}
    - plan: {kind: uav_survey, name: uav_close, rings: 4, views_per_ring: 84, standoff_m: 6}
      buildings: [11]
    - plan: {kind: ground, views: 332}
      buildings: [11]
  split: {test_buildings: [11]}
