# The ggopt documentation site: `mkdocs build --strict` (pip install -e ".[docs]").
# Everything renders offline: the built-in theme, no CDN, no analytics.
site_name: ggopt
site_description: Design optimization of gravity-gradient satellites with damped, hinged booms (after Etkin)
docs_dir: docs
site_dir: site
theme:
  name: readthedocs
  highlightjs: false
  include_homepage_in_sidebar: true
strict: true
hooks:
  - docs/hooks/search_path.py
exclude_docs: |
  hooks/
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

nav:
  - Home: index.md
  - User guide:
      - ggopt modes: guide/modes.md
      - ggopt forced: guide/forced.md
      - ggopt sweep: guide/sweep.md
      - ggopt linearize: guide/linearize.md
      - ggopt simulate: guide/simulate.md
      - ggopt check: guide/check.md
      - ggopt optimize: guide/optimize.md
      - ggopt pareto: guide/pareto.md
      - ggopt yield: guide/yield.md
      - ggopt solar: guide/solar.md
      - ggopt plot: guide/plot.md
      - ggopt reproduce: guide/reproduce.md
      - ggopt report: guide/report.md
      - ggopt batch: guide/batch.md
      - ggopt objectives: guide/objectives.md
      - ggopt presets: guide/presets.md
      - The Python library: guide/library.md
      - Spacecraft descriptions: spacecraft.md
      - Simulation and Floquet stability: simulate.md
      - Pareto fronts: pareto.md
      - Yield: yield.md
      - The global search: optimize-global.md
      - Solar radiation pressure: solar.md
      - Scale-out on Dask: scale.md
  - Conventions: conventions.md
  - The model: model.md
  - CLI reference: cli.md
  - API reference:
      - ggopt: api/ggopt.md
      - ggopt.core: api/core.md
      - ggopt.configs: api/configs.md
      - ggopt.optimizers: api/optimizers.md
      - ggopt.studies: api/studies.md
      - ggopt.reproduce: api/reproduce.md
  - Performance: performance.md
  - Layout and layers: layout.md

markdown_extensions:
  - toc:
      permalink: true
  - tables
  - admonition
  - attr_list
  - md_in_html
  - pymdownx.arithmatex:
      generic: true
  - pymdownx.superfences
  - mkdocs-click

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            show_signature_annotations: true
            separate_signature: true
            heading_level: 2
            merge_init_into_class: true
            filters: ["!^_"]
