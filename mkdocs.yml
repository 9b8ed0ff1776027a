# The documentation site: `make docs` builds it into site/ with --strict (every warning, a broken
# internal link or anchor included, is an error). docs_dir is docs/, where the figures live.
site_name: wmr-gym
site_description: A Gymnasium benchmark of robust trajectory tracking for a wheeled mobile robot under wheel slip and wind.
docs_dir: docs
site_dir: site
strict: true
# The benchmark's own reports beside its result files, and the generated tables the pages include, are not pages.
exclude_docs: |
  results/*/report.md
  results/*/paper.md
  results/tables/
  hooks.py

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Guide:
      - The environment: environment.md
      - The agents: agents.md
      - Benchmark your own agent: your-agent.md
      - The benchmark protocol: benchmark.md
      - Results: results.md
      - Reproducing the paper: paper.md
      - Learning: learning.md
      - Tuning: tuning.md
      - MPC, the bound and regret: mpc.md
      - A learned agent from an expert: distillation.md
      - Scaling out on Ray: ray.md
      - The model format: model-format.md
      - Security: security.md
      - Reproducibility: reproducibility.md
      - Assumptions: assumptions.md
  - Performance: performance.md
  - Development: development.md
  - API reference: api.md
  - Changelog: changelog.md

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - toc.follow

validation:
  nav:
    omitted_files: warn
    not_found: warn
    absolute_links: warn
  links:
    not_found: warn
    absolute_links: warn
    unrecognized_links: warn
    anchors: warn

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.snippets:
      check_paths: true
      base_path: ["."]

hooks:
  - docs/hooks.py

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: ["."]
          options:
            docstring_style: sphinx
            show_source: false
            show_root_heading: true
            heading_level: 2
            members_order: source
            show_signature_annotations: true
            separate_signature: true
            filters: ["!^_"]
