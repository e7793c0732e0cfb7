# The docs site: `pip install -e '.[docs]'`, then `mkdocs serve` (or `mkdocs build --strict`).
# Everything is built offline: no web fonts (theme.font: false), no remote inventories, no
# plugin that downloads; the tutorial is shown as committed, without running it
# (tests/test_tutorial.py runs it, tests/test_docs.py builds the site).
site_name: frozenlab
site_description: A fast, rigorous lab for tabular reinforcement learning on the Frozen Lake
docs_dir: docs
strict: true

theme:
  name: material
  font: false
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy

nav:
  - Home: index.md
  - Tutorial: tutorial.ipynb
  - The algorithms in plain Python: algorithms.md
  - Study files: studies.md
  - The defaults: defaults.md
  - The study's tables: study/tables.md
  - Design: design.md
  - API reference:
      - frozenlab: api/index.md
      - training: api/training.md
      - lakes and models: api/model.md
      - planning: api/planning.md
      - schedules: api/schedules.md
      - Gymnasium and pictures: api/env.md
      - metrics: api/metrics.md
      - studies: api/study.md
      - the report: api/report.md
      - plain learners: api/plain.md

exclude_docs: |
  hooks/
  regenerate.sh
  update_readme.py
  claims_summary.py

hooks:
  - docs/hooks/readme.py
  - docs/hooks/notebook_links.py

markdown_extensions:
  - admonition
  - attr_list
  - md_in_html
  - tables
  - toc:
      permalink: true
  - pymdownx.arithmatex:
      generic: true
  - pymdownx.details
  - pymdownx.highlight
  - pymdownx.superfences

plugins:
  - search
  - mkdocs-jupyter:
      execute: false
      cache: false
      include_source: true
      include_requirejs: false
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            extensions:
              - docs/hooks/roles.py:SphinxRoles
            docstring_style: google
            docstring_options:
              warn_missing_types: false  # the signatures carry the types where there are any
            show_root_heading: true
            show_root_full_path: true
            show_source: false
            members_order: source
            filters: ["!^_"]
            show_signature_annotations: true
            separate_signature: true
            merge_init_into_class: true
