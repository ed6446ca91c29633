# Documentation site: `pip install ".[docs]"`, then `mkdocs serve` (or `mkdocs build --strict`).
# The API reference is generated from the docstrings by mkdocstrings (source read from src/).
site_name: mecanum
site_description: >-
  Dynamics, identification and control of four-wheel Mecanum vehicles, after Tong et al.
  (2024), with the paper's errata corrected
repo_name: mecanum
docs_dir: docs
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - toc.follow
  palette:
    - scheme: default
      toggle:
        icon: material/weather-night
        name: dark mode
    - scheme: slate
      toggle:
        icon: material/weather-sunny
        name: light mode

# Every page of the nav must exist and every page must be in the nav: a missing or an
# omitted page is a warning, which --strict turns into a failed build (kept on purpose).
# tests/test_docs_site.py builds this configuration with the nav reduced to the pages that
# exist, and tolerates only the missing pages it lists as pending (none at present).
# Notebooks are stored without outputs and executed by tests/test_notebooks.py, not by the
# site build (docs/index.md lists them), so they are excluded from the build.
validation:
  nav:
    omitted_files: warn
    not_found: warn
    absolute_links: warn
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn

exclude_docs: |
  notebooks/
  api/*.py

# Sphinx roles in docstrings (:func:`x`) are shown as plain code (see the hook's docstring).
hooks:
  - docs/api/sphinx_roles.py

markdown_extensions:
  - admonition
  - attr_list
  - def_list
  - footnotes
  - tables
  - toc:
      permalink: true
  - pymdownx.details
  - pymdownx.highlight
  - pymdownx.superfences

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: google
            # Several docstrings document two parameters in one entry ("duration_s, dt_s:
            # ..."), which the Google style does not know; render them as written instead
            # of warning (the build is --strict).
            docstring_options:
              warn_unknown_params: false
              warn_missing_types: false
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_symbol_type_heading: true
            members_order: source
            filters: ["!^_"]
            heading_level: 2
            separate_signature: true
            show_signature_annotations: true
            merge_init_into_class: true

nav:
  - Home: index.md
  - Design and conventions: design.md
  - Units and column names: units.md
  - Models:
      - The models: models.md
      - Wheel slip: slip.md
      - Validation: validation.md
      - The paper's errata: errata.md
  - Your own robot: own_robot.md
  - Rich display in Jupyter: display.md
  - Identification: identify.md
  - Control:
      - Fuzzy engine: fuzzy.md
      - The paper's controller: controller.md
  - Engineering:
      - Architecture: architecture.md
      - Sweeps: sweeps.md
      - Reliability: reliability.md
  - API reference:
      - Parameters (vehicle, surface, motor): api/parameters.md
      - Kinematics: api/kinematics.md
      - Dynamics: api/dynamics.md
      - Simulation and Trajectory: api/simulate.md
      - Identification: api/identify.md
      - Control and fuzzy engine: api/control.md
      - Tracking: api/tracking.md
      - Studies: api/studies.md
