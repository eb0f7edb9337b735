site_name: brdffit
site_description: Differentiable BRDF fitting in JAX
repo_name: brdffit
docs_dir: docs
site_dir: site
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - navigation.indexes
    - content.code.copy
    - search.suggest

# `mkdocs build --strict` turns each of these into a failure.
validation:
  omitted_files: warn
  not_found: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

nav:
  - Home: index.md
  - User guide:
      - Getting started: getting-started.md
      - Conventions: conventions.md
      - Models: models.md
      - Data formats: formats.md
      - Fitting: fitting.md
      - Choosing a model: select.md
      - Rendering: rendering.md
      - Plots and the explorer: plots.md
      - CLI reference: cli.md
  - Notebooks:
      # every notebooks/*.ipynb is appended here by docs/hooks.py
      - notebooks/index.md
  - Benchmarks:
      # a page per benchmarks/results/*.md is appended here by docs/hooks.py
      - benchmarks/index.md
  - Design:
      - How the fitter works: design/fitter.md
      - Decisions: design/decisions.md
      - Contributing: contributing.md
  - API reference:
      - api/index.md
      - Models: api/models.md
      - Terms and frame: api/terms.md
      - Parameters and registry: api/parameters.md
      - Samples, tables, materials: api/data.md
      - brdffit.io: api/io.md
      - brdffit.fit: api/fit.md
      - brdffit.render: api/render.md
      - brdffit.plot: api/plot.md
      - brdffit.select: api/select.md
      - brdffit.export: api/export.md
      - data_synth: api/data_synth.md
      - brdffit.cli: api/cli.md

exclude_docs: |
  hooks.py
  griffe_rst.py

hooks:
  - docs/hooks.py

plugins:
  - search
  - mkdocs-jupyter:
      # the committed notebooks carry no outputs; `make test` executes them
      execute: false
      include: ["notebooks/*.ipynb"]
      include_source: true
  - mkdocstrings:
      handlers:
        python:
          paths: [src, .]
          options:
            extensions:
              - griffe_sphinx
              - docs/griffe_rst.py:RstToMarkdown
            docstring_style: google
            show_root_heading: true
            show_root_full_path: true
            show_source: false
            show_signature_annotations: false
            separate_signature: true
            members_order: source
            heading_level: 2
            filters: ["!^_"]
            show_if_no_docstring: false
            docstring_options:
              warn_unknown_params: false
              warn_missing_types: false

markdown_extensions:
  - admonition
  - attr_list
  - md_in_html
  - tables
  - toc:
      permalink: true
  - pymdownx.arithmatex:
      generic: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.details
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true

extra_javascript:
  - javascripts/mathjax.js
  - https://cdn.jsdelivr.net/npm/mathjax@3/es5/tex-mml-chtml.js
