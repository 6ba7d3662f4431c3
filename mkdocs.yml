site_name: idmts-env
site_description: >-
  The IDMTS car-following model (IDM+ with a task-saturation driven behaviour-adaptation
  regime) for traffic-flow and reinforcement-learning research.
site_dir: site
docs_dir: docs

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight
  palette:
    - media: "(prefers-color-scheme: light)"
      scheme: default
      primary: indigo
      accent: indigo
      toggle:
        icon: material/weather-night
        name: Switch to dark mode
    - media: "(prefers-color-scheme: dark)"
      scheme: slate
      primary: indigo
      accent: indigo
      toggle:
        icon: material/weather-sunny
        name: Switch to light mode

markdown_extensions:
  - admonition
  - tables
  - attr_list
  - def_list
  - footnotes
  - toc:
      permalink: true
  - pymdownx.details
  - pymdownx.superfences
  - pymdownx.highlight:
      anchor_linenums: true
  - pymdownx.inlinehilite
  - pymdownx.arithmatex:
      generic: true

extra_javascript:
  - javascripts/mathjax.js
  - https://cdn.jsdelivr.net/npm/mathjax@3/es5/tex-mml-chtml.js

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: numpy
            show_root_heading: true
            show_root_full_path: true
            show_source: false
            show_submodules: false
            show_if_no_docstring: true
            members_order: source
            filters: public
            heading_level: 2
            merge_init_into_class: true
            separate_signature: true
            show_signature_annotations: false
            docstring_section_style: table

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - The model: model.md
  - User guide:
      - Vehicles in highway-env: guide/vehicles.md
      - Distraction: guide/distraction.md
      - Environments: guide/environments.md
      - Compiled highway: guide/highway_fast.md
      - Workload manager on NGSIM leaders: guide/workload.md
      - Wrappers for any scene: guide/wrappers.md
      - SUMO: guide/sumo.md
      - Calibration: guide/calibration.md
      - Sensitivity and recovery: guide/uncertainty.md
      - Reinforcement learning: guide/rl.md
      - Reproducing the paper: guide/analysis.md
  - Data: data.md
  - Architecture: architecture.md
  - API reference:
      - Overview: reference/index.md
      - idmts_env.models: reference/models.md
      - idmts_env.sim: reference/sim.md
      - idmts_env.vehicles: reference/vehicles.md
      - idmts_env.population: reference/population.md
      - idmts_env.distraction: reference/distraction.md
      - idmts_env.impairment: reference/impairment.md
      - idmts_env.envs: reference/envs.md
      - idmts_env.wrappers: reference/wrappers.md
      - idmts_env.traffic, config, episodes: reference/traffic.md
      - idmts_env.sumo: reference/sumo.md
      - idmts_env.calibration: reference/calibration.md
      - idmts_env.rl: reference/rl.md
      - idmts_env.analysis: reference/analysis.md
      - idmts_env.stats: reference/stats.md

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
