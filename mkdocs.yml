site_name: mascot
site_description: Multi-agent systems control toolkit — adaptive fuzzy Nussbaum consensus tracking with unknown control directions and actuator faults
docs_dir: docs
site_dir: site
strict: true
# The scripts are run by gen_pages.py (examples) or by hand (the README's figure), not published.
exclude_docs: |
  *.py
copyright: MIT licence

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Mathematics: mathematics.md
  - User guide:
      - Problems: guide/problems.md
      - Controllers: guide/controllers.md
      - Faults: guide/faults.md
      - Results and metrics: guide/results.md
      - Scenario files: guide/scenario-files.md
      - Scenario file reference: reference/scenario-keys.md
      - Comparing schemes: guide/comparison.md
      - Studies at scale: guide/sweeps.md
      - Digital and networked controllers: guide/implementation.md
      - Solvers and what combines: guide/solvers.md
      - Tuning gains: guide/tuning.md
      - Writing your own controller: guide/own-controller.md
  - Findings:
      - Reproducing the paper: findings/reproduction.md
      - Comparing schemes: findings/comparison.md
      - Every control direction: findings/directions.md
      - What survives implementation: findings/implementation.md
      - Gains that work: findings/tuning.md
  - Examples:
      - examples/index.md
      - A first simulation: examples/quickstart.md
      - The paper's Case 1: examples/paper_case1.md
      - The paper's Case 2: examples/paper_case2.md
      - Comparing schemes: examples/comparison.md
      - Every control direction: examples/directions.md
      - Your own problem: examples/own_problem.md
      - Your own controller: examples/own_controller.md
      - A digital, networked controller: examples/digital.md
      - Nussbaum functions: examples/nussbaum_functions.md
      - The dead-zone: examples/dead_zone.md
  - Speed: speed.md
  - API reference:
      - Overview: reference/index.md
      - mascot.problem: reference/problem.md
      - mascot.control: reference/control.md
      - mascot.pipeline: reference/pipeline.md
      - mascot.simulation: reference/simulation.md
      - mascot.analysis: reference/analysis.md
      - mascot.plotting: reference/plotting.md
      - mascot.cases: reference/cases.md
      - mascot.studies: reference/studies.md
      - mascot.tuning: reference/tuning.md
      - mascot.scenario: reference/scenario.md
      - mascot.app: reference/app.md
      - mascot.testing: reference/testing.md
      - Extending mascot: reference/extending.md
  - Changelog: changelog.md

plugins:
  - search
  - gen-files:
      scripts:
        - docs/gen_pages.py
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            heading_level: 2
            members_order: source
            separate_signature: true
            show_signature_annotations: true
            filters: ["!^_"]
            merge_init_into_class: true

markdown_extensions:
  - admonition
  - attr_list
  - md_in_html
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.highlight
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true
