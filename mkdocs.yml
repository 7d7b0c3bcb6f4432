site_name: freqmap
site_description: Lowest-natural-frequency maps of hydraulic log cranes and the adaptive command filter that uses them
repo_url: https://github.com/freqmap/freqmap
docs_dir: docs
strict: true
exclude_docs: |
  _hooks.py
hooks:
  - docs/_hooks.py
validation:
  nav:
    omitted_files: warn
    not_found: warn
  links:
    not_found: warn
    anchors: warn

theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy

markdown_extensions:
  - admonition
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

plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: ["."]
          options:
            docstring_style: numpy
            show_source: true
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            heading_level: 3

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Equations and code: equations.md
  - File formats: formats.md
  - On the controller: controller.md
  - Commands: commands/index.md
  - Python API: api.md
  - Exudyn notes: exudyn-notes.md
