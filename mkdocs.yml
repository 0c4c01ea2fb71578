site_name: mjgait
site_description: >-
  A planar passive-knee walker with arc feet: how crouch gait can dynamically induce
  stiff-knee gait, in an exact hybrid model and in MuJoCo
docs_dir: docs
site_dir: site
strict: true
# docs/hooks.py adds the committed figures of renders/ (what `make renders` writes) to the
# site as renders/*, and fills in the WalkerParams field table of api/params.md
hooks:
  - docs/hooks.py
exclude_docs: |
  hooks.py

nav:
  - Home: index.md
  - In Python: python.md
  - The model: model.md
  - Commands: commands.md
  - Studies: studies.md
  - Where stable walking ends: edges.md
  - The classic passive walkers: classic.md
  - Explorer: explorer.md
  - OpenSim: opensim.md
  - Patients: patient.md
  - Engine cross-check: crosscheck.md
  - Performance: performance.md
  - Package layout: layout.md
  - API:
      - api/index.md
      - Parameters: api/params.md
      - Gaits: api/gait.md
      - Engines and steps: api/engines.md
      - Studies: api/studies.md

theme:
  name: material
  font: false            # no Google Fonts: the site works offline
  features:
    - navigation.sections
    - content.code.copy

plugins:
  - search
  - offline              # the built site also works opened from the file system
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            # the docstrings are plain text with ``code`` spans, not Google/NumPy sections
            docstring_style: null
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_signature_annotations: true
            separate_signature: true
            members_order: source
            filters: ["!^_"]
            heading_level: 2

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
