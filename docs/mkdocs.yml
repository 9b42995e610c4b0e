# The documentation site: pip install -e ".[docs]" && mkdocs serve -f docs/mkdocs.yml
# Checked by tests/test_docs.py (mkdocs build --strict -f docs/mkdocs.yml).
site_name: swarm
site_description: Simulate and design magnetically driven elastic microswimmers
docs_dir: pages
site_dir: ../site
strict: true
# with strict, a link to a missing page or heading anchor fails the build (mkdocs >= 1.6)
validation:
  anchors: warn
  unrecognized_links: warn
  omitted_files: warn
  absolute_links: warn
theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
hooks:
  - hooks.py
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.highlight
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [..]
          options:
            show_source: false
            show_root_heading: true
            heading_level: 2
            docstring_style: sphinx
            show_signature_annotations: false
            members_order: source
validation:
  nav:
    omitted_files: info
    not_found: warn
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn
nav:
  - Home: index.md
  - Tutorials:
      - Getting started: tutorials/getting-started.md
  - How-to guides:
      - Design a schedule: how-to/design.md
      - Robust addressing: how-to/robust-addressing.md
      - Robust design against real variation: how-to/robust-design.md
      - Design for the floor of a real chamber: how-to/floor-design.md
      - Closed-loop addressing: how-to/closed-loop.md
      - Optimize a design: how-to/optimize.md
      - Analyses: how-to/analyses.md
      - Speed against frequency: how-to/frequency-sweep.md
      - Export trajectories: how-to/trajectories.md
      - See a run without a display: how-to/view-headless.md
      - Run on a cluster: how-to/cluster.md
      - Secure the cluster: how-to/cluster-security.md
      - Extend swarm: how-to/extending.md
  - Reference:
      - Commands: reference/commands.md
      - Scenario files: reference/scenario.md
      - Field kinds: reference/fields.md
      - Solver settings: reference/solver.md
      - Bad input, interrupts and faults: reference/inputs-and-outputs.md
      - Recordings: reference/recordings.md
      - Physical units: reference/units.md
      - Dependency versions: reference/versions.md
      - Python API: reference/api.md
  - Explanation:
      - "SPEC: the model": explanation/model.md
      - "The laboratory's physics": explanation/laboratory.md
      - The engine: explanation/engine.md
      - Kernels: explanation/kernels.md
      - The CUDA path, measured without a GPU: explanation/gpu.md
      - The record of the CUDA budget: explanation/gpu-record.md
      - Architecture: explanation/architecture.md
      - Accuracy: explanation/accuracy.md
      - Measured performance: explanation/performance.md
  - About and contributing: about.md
