# The API reference, built from the docstrings (mkdocs + mkdocstrings): `mkdocs build --strict`
# (tests/test_packaging.py builds it, offline, with warnings as errors). The guides are docs/*.md.
site_name: hrcopt API reference
site_description: The Python API of hrcopt (Zakaria et al., Front. Robot. AI 2021), from its docstrings.
docs_dir: docs/api
site_dir: site
theme:
  name: mkdocs
  highlightjs: false
nav:
  - Overview: index.md
  - hrcopt: hrcopt.md
  - hrcopt.core: core.md
  - hrcopt.metrics: metrics.md
  - hrcopt.methods: methods.md
  - hrcopt.strategies: strategies.md
  - hrcopt.humans: humans.md
  - hrcopt.sim: sim.md
  - hrcopt.tasks: tasks.md
  - hrcopt.study: study.md
  - hrcopt.scenario: scenario.md
  - hrcopt.interop: interop.md
  - hrcopt.robot: robot.md
  - hrcopt.lab: lab.md
  - hrcopt.service: service.md
  - hrcopt.report: report.md
  - hrcopt.errors, hrcopt.files and hrcopt.compiled: errors.md
plugins:
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: sphinx
            show_submodules: true
            members_order: source
            show_source: false
            show_root_heading: true
            heading_level: 1
