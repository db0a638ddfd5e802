site_name: dea-gym
site_description: A Gymnasium environment and control benchmark for soft dielectric elastomer actuators
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
nav:
  - Getting started: index.md
  - The environment: environment.md
  - The digital twins: twin.md
  - Your own actuator: calibration.md
  - Hardware sources: hardware_sources.md
  - Agents: agents.md
  - Benchmark and leaderboard: benchmark.md
  - RL agents: rl.md
  - Performance: performance.md
  - Changelog: changelog.md
  - Architecture: architecture.md
  - The paper: paper.md
  - API reference: api.md
markdown_extensions:
  - tables
  - admonition
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.highlight
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: sphinx
            show_source: false
            show_root_heading: true
            heading_level: 3
            merge_init_into_class: true
