site_name: ballplate
site_description: FMI co-simulation components of the ball-plate manipulator and its time-state controller
repo_url: https://github.com/ballplate/ballplate
docs_dir: docs
site_dir: site
strict: true
exclude_docs: |
  hooks/
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
hooks:
  - docs/hooks/variables.py
  - docs/hooks/notebook.py
markdown_extensions:
  - tables
  - toc:
      permalink: true
  - admonition
  - pymdownx.superfences
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            show_source: false
            show_root_heading: true
            heading_level: 2
            members_order: source
            docstring_style: google
            show_if_no_docstring: false
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
nav:
  - Home: index.md
  - Installing: install.md
  - Supported platforms: platforms.md
  - Getting started: getting-started.md
  - The command line: command-line.md
  - Scenario and sweep files: formats.md
  - Troubleshooting: troubleshooting.md
  - The model:
      - The model and the paper: model.md
      - The turn rules: turn-rules.md
      - Orientation control: orientation.md
      - A realistic rig: rig.md
  - The FMUs:
      - What an FMU carries: fmus.md
      - Variables: variables.md
      - Errors: errors.md
      - FMI 3.0: fmi3.md
      - Using them in other tools: other-tools.md
  - Running:
      - The master and scenarios: master.md
      - Sweeps and robustness maps: sweeps.md
      - Watching a run: watching.md
  - Performance: performance.md
  - Reliability: reliability.md
  - Development: development.md
  - API reference:
      - The model: reference/model.md
      - The master: reference/cosim.md
      - Analysis: reference/analysis.md
