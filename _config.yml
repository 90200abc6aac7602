# Jupyter Book 1.x configuration (Sphinx based). Build with scripts/book.sh.
title: "Facial Animation Retargeting with Recurrent Neural Networks: an executable reproduction"
author: "The retarget_lib authors"
copyright: "2026"
logo: ""
only_build_toc_files: true
exclude_patterns:
  - .venv
  - .venv/**
  - src
  - tests
  - benchmarks
  - scripts
  - _build
  - "**/.ipynb_checkpoints"
  - README.md
  - ".*"
  - "**/.*"

execute:
  # Chapters are stored with their outputs (scripts/execute.sh writes them with
  # the `book` profile); the build only renders them, so it is fast and the
  # pages show exactly what nbval checked.
  execute_notebooks: "off"

parse:
  myst_enable_extensions:
    - dollarmath
    - amsmath
    - colon_fence
    - deflist

bibtex_bibfiles:
  - book/references.bib

sphinx:
  extra_extensions:
    - sphinx_exercise
  config:
    # Solutions are collapsed dropdowns (":class: dropdown" on each); set
    # hide_solutions to true to leave them out of the built book entirely.
    hide_solutions: false
    bibtex_reference_style: author_year
    suppress_warnings: ["mystnb.unknown_mime_type"]
    html_show_copyright: false
    nb_merge_streams: true
    # Markdown that code cells display (tables from retarget_lib.report) is
    # parsed as MyST, so pipe tables render as tables.
    nb_render_markdown_format: myst

# Where the book's source lives: this one setting drives the repository button
# and the Binder and Colab launch buttons of every chapter. Point it at your
# own fork (and push the fork) before publishing the book.
repository:
  url: https://github.com/retarget-lib/facial-retargeting-book
  path_to_book: ""
  branch: main

html:
  use_repository_button: true
  use_issues_button: false
  use_edit_page_button: false

launch_buttons:
  notebook_interface: jupyterlab
  binderhub_url: "https://mybinder.org"
  colab_url: "https://colab.research.google.com"
