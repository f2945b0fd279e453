# The documentation site: python -m mkdocs build --strict (CI builds it; pip install ".[docs]").
site_name: furuta-bench
site_description: A benchmark suite for controllers of rotary inverted (Furuta) pendulums and related balance systems, on MuJoCo plants.
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - search.suggest
nav:
  - Home: index.md
  - Using it: usage.md
  - Controllers: controllers.md
  - Devices: devices.md
  - Settings: settings.md
  - Results:
      - Default suite: suite.md
      - Robustness leaderboard: leaderboard.md
      - Seed papers reproduced: reproduction.md
      - Analytic models against MuJoCo: fidelity.md
      - Speed: speed.md
  - Determinism: determinism.md
  - Studies:
      - Robustness and sweeps: robustness.md
      - Identification: identification.md
      - QUBE inertia disk and ILC: qube_disk.md
      - Lego NXT: nxt.md
      - GP-MPC: gp.md
      - Gymnasium and learned policies: gym.md
  - Architecture: architecture.md
  - API: api.md
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            show_source: false
            docstring_style: google
            show_root_heading: true
            heading_level: 2
markdown_extensions:
  - tables
  - admonition
  - toc:
      permalink: true
