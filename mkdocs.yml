# The documentation site. Build it from the repository root with one command:
#   mkdocs build --strict      (or `mkdocs serve` to read it at http://127.0.0.1:8000)
# `--strict` turns every warning (a broken link or anchor, a page missing from the nav,
# a docstring mkdocstrings cannot read) into a failure; tests/test_docs.py runs it.
site_name: smm_pin
site_description: Self-motion manifolds of redundant robots, on any URDF robot through Pinocchio.
docs_dir: docs
site_dir: site
strict: true
# docs/hooks/ holds build code, not pages.
exclude_docs: |
  hooks/
hooks:
  - docs/hooks/sphinx_roles.py

theme:
  name: material
  font: false # no web fonts: the site loads nothing from outside the repository's build
  features:
    - navigation.sections
    - navigation.indexes
    - navigation.top
    - content.code.copy
  palette:
    - scheme: default
      primary: indigo

# Links that do not resolve are errors (with --strict), anchors too.
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Architecture: architecture.md
  - Methods:
      - Sweep: methods/sweep.md
      - "The ssik sweep of 7-DOF arms": sweep-ssik.md
      - Atlas (continuation): methods/atlas.md
      - Cellular automata: methods/ca.md
      - Hybrid: methods/hybrid.md
      - Results on the paper's case: results.md
  - Using smm_pin:
      - Tasks: tasks.md
      - Robots and your own URDF: robots.md
      - Collisions and scenes: collisions.md
      - Workspace maps: maps.md
      - Self-motion paths: paths.md
      - Tool-path planning: plan.md
      - "smm plan: inputs and outputs": plan-cli.md
      - Topology of a component: topology.md
      - Command line: cli.md
      - File formats: formats.md
      - Errors, budgets and limits: limits.md
  - Tutorials:
      - tutorials/index.md
      - 1 · Reproduce Table 2: tutorials/01_reproduce_table2.md
      - 2 · Your own URDF: tutorials/02_own_urdf.md
      - 3 · Panda with an axis task: tutorials/03_panda_axis_task.md
      - 4 · Animate a self-motion: tutorials/04_animate_self_motion.md
      - 5 · A sweep plugin for your arm: tutorials/05_sweep_plugin.md
      - 6 · Analytic against numeric paths: tutorials/06_analytic_vs_numeric_paths.md
      - 7 · A workspace map: tutorials/07_workspace_map.md
      - 8 · Collisions: tutorials/08_collisions.md
      - 9 · Plan along a tool path: tutorials/09_plan_tool_path.md
  - API reference: api.md
  - Changelog: changelog.md

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.highlight
  - pymdownx.snippets:
      # The tutorials include examples/*.py and the changelog CHANGELOG.md from the
      # repository root; a missing file fails the build.
      base_path: [!relative $config_dir]
      check_paths: true

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            # Some public signatures leave a type to the docstring's prose (a Robot or
            # its name, a Dask scheduler or a string): do not fail the build on that.
            docstring_options:
              warn_missing_types: false
            show_source: false
            show_root_heading: true
            show_root_full_path: false
            heading_level: 3
            members_order: source
            show_signature_annotations: true
            separate_signature: true
            filters: ["!^_"]
