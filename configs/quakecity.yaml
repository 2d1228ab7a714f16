# A QuakeCity-like dataset (the paper's section 4.1): twelve damaged buildings, each
# in its own city block, surveyed by UAV (four rings of 96 views covering the whole
# height); the twelfth is also photographed from the ground and is the test split.
# 12 x 4 x 96 + 80 = 4,688 frames at 1920x1080, like the paper's 4,688 images.
#   rastergen generate configs/quakecity.yaml --out out/quakecity   (hours on 2 cores)
seed: 2023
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
    - plan: {kind: uav_survey, rings: 4, views_per_ring: 96, standoff_m: 12}
    - plan: {kind: ground, views: 80}
      buildings: [11]
  split: {test_buildings: [11]}
