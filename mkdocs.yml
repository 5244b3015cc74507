# The documentation site: `pip install '.[docs]'`, then `mkdocs serve` (browse) or
# `mkdocs build --strict` (what .ci/run does: a broken link or a page missing from the
# nav below fails the build).  The pages are docs/*.md; README.md is the front page of
# the repository and links into them.
site_name: mmgen
site_description: Symbolic code generation of Lyapunov-based controllers for multiple n-link nonholonomic mobile manipulators
docs_dir: docs
site_dir: site
strict: true
theme:
  name: readthedocs
markdown_extensions:
  - toc:
      permalink: true
  - tables
  - admonition
  - pymdownx.superfences
validation:
  nav:
    omitted_files: warn
    not_found: warn
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          options:
            docstring_style: sphinx
            show_source: false
            show_root_heading: true
            members_order: source
            merge_init_into_class: true
nav:
  - Home: index.md
  - Use:
      - Scenarios: scenarios.md
      - Mixed fleets: mixed_fleets.md
      - Commands: commands.md
      - Simulation: simulation.md
      - Detours: detours.md
      - Figures: figures.md
      - Campaigns: campaigns.md
      - Tuning: tuning.md
  - The science:
      - The paper's scenario: paper-scenario.md
      - The check of the paper: paper-check.md
      - Science tables: science.md
      - At the target, and the defaults: analysis.md
  - The code:
      - The generated solver: solver.md
      - Embedding the C: embedding.md
      - The controller as a robot runs it: implementation.md
      - Scale and speed: benchmarks.md
      - Tests: tests.md
      - Python API: api.md
