# The documentation: `mkdocs build --strict` (offline; tests/project/test_docs.py runs it in the default suite).
site_name: milpdesign
site_description: Exact Pareto-optimal co-design of heterogeneous multi-robot fleets
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  font: false   # no web fonts: the pages work offline
  features:
    - content.code.copy
nav:
  - Home: index.md
  - Quickstart: quickstart.md
  - Study files: studies.md
  - Catalogs: catalogs.md
  - Command line: cli.md
  - Python API: api.md
  - Reports and decisions: reports.md
  - Areas in lon/lat and missions: missions.md
  - Robust co-design: robust.md
  - Side constraints: constraints.md
  - Lazy exact fronts: lazy.md
  - Architecture: architecture.md
  - Performance: performance.md
  - Deviations from the paper: deviations.md
  - Input limits: limits.md
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            show_source: false
markdown_extensions:
  - tables
  - admonition
  - toc:
      permalink: true
