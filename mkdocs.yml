# The documentation site: `mkdocs build --strict` (tests/test_docs_site.py builds it in CI).
# Everything it needs is installed by the `docs` extra and read from disk: no fonts,
# plugins or inventories are fetched at build time.
site_name: frametree
site_description: A frame tree of unit dual quaternions, with YAML scene files, a CLI, an HTTP service and a zenoh bus.
docs_dir: docs
exclude_docs: |
  hooks/
strict: true
validation:
  nav:
    omitted_files: warn
    not_found: warn
  links:
    not_found: warn
    anchors: warn
    unrecognized_links: warn

theme:
  name: material
  font: false            # the system's fonts: nothing fetched from a font service
  features:
    - navigation.sections
    - navigation.top
    - toc.follow
    - search.highlight
    - content.code.copy
  palette:
    - scheme: default
      toggle: {icon: material/weather-night, name: Dark mode}
    - scheme: slate
      toggle: {icon: material/weather-sunny, name: Light mode}

hooks:
  - docs/hooks/cli_reference.py

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: numpy
            show_root_heading: true
            show_root_full_path: true
            show_source: false
            show_signature_annotations: true
            signature_crossrefs: true
            members_order: source
            filters: ["!^_"]
            merge_init_into_class: true
            heading_level: 3

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: [.]
      check_paths: true

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Conventions: conventions.md
  - Guides:
      - The library: guides/library.md
      - The command line: guides/command-line.md
      - Moving frames: guides/moving-frames.md
      - Joints: guides/joints.md
      - Geometry: guides/geometry.md
      - Velocities and uncertainty: guides/velocities.md
      - Formats: guides/formats.md
      - Foxglove and rerun: guides/foxglove-rerun.md
      - Pictures and the viewer: guides/pictures.md
      - The service: guides/service.md
      - Streams and the bus: guides/streams.md
      - Waiting for a pose: guides/waiting.md
      - ROS 2 over Zenoh: guides/ros2.md
      - Security: security.md
  - Reference:
      - Scene files: scene-files.md
      - Command line: cli.md
      - Library API: api.md
  - Benchmarks: benchmarks.md
  - Developing frametree: development.md
  - Changelog: changelog.md
