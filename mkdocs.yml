site_name: deltatol
site_description: How manufacturing tolerances of a robot's links move its tool point
repo_url: null
docs_dir: docs
exclude_docs: |
  hooks/
theme:
  name: material
  font: false  # system fonts: the site loads nothing from the network
  features:
    - navigation.sections
    - toc.follow
extra_css:
  - stylesheets/extra.css
nav:
  - Home: index.md
  - Tutorial: tutorial.md
  - Your own robot: own-robot.md
  - From a ROS workspace: ros.md
  - Tolerance files: tolerance-files.md
  - Methods: methods.md
  - The papers' studies: studies.md
  - Limits: limits.md
  - Security: security.md
  - Speed: speed.md
  - API reference: api.md
  - CLI reference: cli.md
markdown_extensions:
  - toc:
      permalink: true
  - tables
  - admonition
  - pymdownx.highlight  # Pygments at build time: no script from the network
  - pymdownx.superfences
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
            docstring_style: google
            show_source: false
            show_root_heading: true
            show_signature_annotations: true
            separate_signature: true
            members_order: source
            filters: ["!^_"]
            heading_level: 3
