# The docs site: `make docs` builds it into site/ (mkdocs build --strict: any warning — a broken
# link or anchor, a page left out of the nav, a docstring griffe cannot parse — fails the build;
# tests/test_docs_site.py runs the same build). The pages are docs/; the API reference is
# rendered from the numpydoc docstrings by mkdocstrings (docs/api/).
site_name: hoisttwin
site_description: Digital twin of an elevator hoisting machine (Sokka 2018)
docs_dir: docs
site_dir: site
strict: true
hooks:
  - tools/mkdocs_hooks.py
theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - search.highlight
    - content.code.copy
# Every warning a page can raise is an error under --strict: links to missing pages, anchors
# that no heading defines, and pages that are in docs/ but not in the nav.
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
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
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_root_full_path: false
            members_order: source
            show_signature_annotations: true
            separate_signature: true
            filters: ["!^_"]
nav:
  - Home: index.md
  - Getting started:
      - Command line: cli.md
      - Python API: python_api.md
      - Outputs: outputs.md
      - Interactive viewer: viewer.md
      - Notebooks: notebooks.md
  - The model:
      - Overview: overview.md
      - Equations: model.md
      - Drive control: control.md
      - Rope slip: slip.md
      - Ropes beyond lumped masses: ropes.md
      - "Segmented MuJoCo twin: the core's per-step body": segmented_twin.md
      - "Segmented MuJoCo twin: the held car and the zero start": segmented_held_car.md
      - "Hoistway: roping, compensation ropes": hoistway.md
      - "Hoistway on N-link ropes": hoistway_chain.md
      - Events and traction tests: events.md
      - "Safety chain: governor, safety gear, buffers, brake sets": safety_chain.md
      - Events (developer note): events_model.md
      - Virtual sensors: virtual_sensors.md
      - Ride quality: ride_quality.md
      - Solvers: solvers.md
      - Time-step convergence: convergence.md
  - Studies:
      - Thesis replication: replication.md
      - Slip study: slip_study.md
      - Rope study: rope_study.md
      - Benchmarks: benchmarks.md
  - Tools:
      - Sweeps: sweeps.md
      - Measured data: measured_data.md
      - "Observer: virtual sensors from measurements": observer.md
      - "Identification: parameters from logs": identify.md
      - "Condition monitoring: alarms from logs": monitor.md
      - "Live link: OPC UA beside the machine": live.md
      - Rendering: rendering.md
      - FMU: fmu.md
      - Reliability: reliability.md
  - Development: development.md
  - API reference:
      - hoisttwin: api/index.md
      - simulate and build_case: api/simulate.md
      - RunResult and load_run: api/result.md
      - Parameters: api/params.md
