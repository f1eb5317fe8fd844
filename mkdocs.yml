site_name: rmptree
site_description: Robot motion from trees of smooth maps (RMPflow)
docs_dir: docs
site_dir: site
strict: true
exclude_docs: |
  _ext/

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
  - pymdownx.superfences
  - pymdownx.highlight

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: null
            show_source: false
            show_root_heading: true
            show_submodules: false
            members_order: source
            filters: ["!^_"]
            heading_level: 2
            extensions:
              - docs/_ext/rst_roles.py:RstRoles

validation:
  nav:
    omitted_files: warn
    not_found: warn
    absolute_links: warn
  links:
    not_found: warn
    anchors: warn
    unrecognized_links: warn

nav:
  - Home: index.md
  - User guide:
      - Trees and concepts: guide/trees.md
      - Maps and leaves: guide/maps-leaves.md
      - Robots: guide/robots.md
      - The world and obstacles: guide/world.md
      - Avoidance: guide/avoidance.md
      - Global guidance: guide/guidance.md
      - Limits and the command stage: guide/limits.md
      - Simulation (MuJoCo): guide/simulation.md
      - Recording (Rerun): guide/recording.md
      - Running the benchmarks: guide/benchmarks.md
      - Interoperability: guide/interop.md
      - Extending: guide/extending.md
      - Errors and limitations: guide/limitations.md
  - Benchmarks: benchmarks.md
  - Design: design.md
  - API reference:
      - rmptree: api/rmptree.md
      - rmptree.maps: api/maps.md
      - rmptree.leaves: api/leaves.md
      - rmptree.world: api/world.md
      - rmptree.presets: api/presets.md
      - rmptree.plan: api/plan.md
      - rmptree.sim: api/sim.md
      - rmptree.record: api/record.md
      - rmptree.interop: api/interop.md
      - rmptree.benchmark: api/benchmark.md
      - Limits and the command stage: api/limits.md
      - rmptree.linalg and rmptree.surfaces: api/linalg.md
