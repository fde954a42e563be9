site_name: L2ROV ground-control station
site_description: >-
  Ground-control station and simulator for small underwater vehicles, with the
  saturation-based NLPD/NLPD+ depth and yaw controllers
docs_dir: docs
site_dir: site
strict: true
# the griffe extension beside the reference pages is build code, not a page
exclude_docs: |
  *.py

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - navigation.indexes
    - toc.follow
    - search.highlight
    - content.code.copy
  palette:
    - scheme: default
      primary: indigo
      toggle:
        icon: material/brightness-7
        name: Dark mode
    - scheme: slate
      primary: indigo
      toggle:
        icon: material/brightness-4
        name: Light mode

# every one of these is a warning, and --strict makes a warning fail the build
validation:
  nav:
    omitted_files: warn
    not_found: warn
    absolute_links: warn
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn

markdown_extensions:
  - admonition
  - attr_list
  - md_in_html
  - tables
  - def_list
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.inlinehilite
  - pymdownx.superfences
  - pymdownx.details

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: sphinx
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_signature_annotations: true
            separate_signature: true
            members_order: source
            filters: ["!^_"]
            heading_level: 2
            extensions:
              - docs/reference/roles.py:SphinxRoles

nav:
  - Home: index.md
  - Using the station:
      - Flying: flying.md
      - The dashboard: dashboard.md
      - Access control: access.md
      - REST API: api.md
      - Dives:
          - Recording, replay, export: dives.md
          - Dive files, checks and salvage: dive-files.md
      - Foxglove, live and in replay: foxglove.md
      - Missions and the client: missions.md
      - System identification: identification.md
      - Tuning:
          - Studies and tuning: tuning.md
          - Tuning in the station: tuning-station.md
  - Vehicles and links:
      - Vehicle files: vehicles.md
      - The serial link and failsafes: failsafes.md
      - The serial protocol: protocol.md
      - ArduSub over MAVLink: ardusub.md
      - "MAVLink: what the code relies on": mavlink.md
  - The paper:
      - Reproducing the paper: reproduce.md
      - Where the code departs from it: paper.md
  - Design:
      - Architecture: architecture.md
      - Benchmarks: benchmarks.md
      - Tests: tests.md
  - API reference:
      - reference/index.md
      - Python client: reference/client.md
      - Control laws: reference/control.md
      - Reading dives: reference/recording.md
      - Vehicle files: reference/vehicle.md
