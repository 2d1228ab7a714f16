site_name: rastergen
site_description: >-
  Synthetic inspection testbeds of earthquake-damaged RC buildings: physics-based
  damage, headless raster rendering, exact labels.
docs_dir: docs
strict: true
theme:
  name: material
  font: false        # no web fonts fetched from outside: the system fonts
  features:
    - navigation.sections
    - toc.follow
markdown_extensions:
  - toc:
      permalink: true
  - tables
  - fenced_code
nav:
  - Getting started: index.md
  - Configs: configs.md
  - Structural analysis: structure.md
  - Damage model: damage.md
  - Materials: materials.md
  - Rendering: rendering.md
  - The Cycles backend: cycles.md
  - Camera model: camera_model.md
  - Dataset generation: dataset.md
  - Prepared scenes: store.md
  - Scale-out on Ray: cluster.md
  - Flight-path sweeps: sweep.md
  - Trajectory tuner: tune.md
  - Evaluating a model: evaluate.md
  - Benchmarks: benchmarks.md
  - Development: development.md
validation:
  links:
    anchors: warn    # with strict: a link to a missing heading fails the build
