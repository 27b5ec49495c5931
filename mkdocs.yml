# The documentation site: `.venv/bin/mkdocs serve` to read it, `mkdocs build --strict` (run by
# scripts/test.sh) to check it. Builds offline: no plugin fetches anything. Tables of measured
# figures and the references are generated at build time by scripts/docsgen.py (the hook).
site_name: vinenav
site_description: Local motion planner for vineyard rows with an RGB-D camera
docs_dir: docs
use_directory_urls: false  # the built site also reads from disk (file://)
strict: true
theme:
  name: material
  font: false  # no web fonts: the site is read offline too
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
  palette:
    primary: green
hooks:
  - scripts/docsgen.py
markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.details
  - pymdownx.superfences
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Guide:
      - The planner: guide/planner.md
      - Simulator: guide/simulator.md
      - CNN backup: guide/cnn.md
      - Edge export and runtime: guide/edge.md
      - ROS nodes: guide/ros.md
      - Recordings and field learning: guide/recordings.md
  - Results:
      - At a glance: results/index.md
      - Detector: results/detector.md
      - Simulator: results/simulator.md
      - Benchmarks: results/benchmarks.md
      - CNN: results/cnn.md
  - Reference:
      - Command line: reference/cli.md
      - Configuration: reference/configuration.md
      - ROS parameters: reference/ros-parameters.md
      - Modules: reference/modules.md
  - Development:
      - Development: development.md
      - Internal contracts: CONTRACTS.md
