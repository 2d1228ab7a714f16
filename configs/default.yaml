# The README's default run: build the corner-building preset and export it.
seed: 1
building: corner-1
geometry:
  texel_mm: 2.0
