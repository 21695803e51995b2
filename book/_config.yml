# Jupyter Book v1 (Sphinx).  The notebooks are executed by papermill beforehand
# (make reproduce), never by the book; the build must work with no network.
title: "repswitch: repetitive control with a switching law"
author: repswitch contributors
copyright: "2026"
only_build_toc_files: true

execute:
  execute_notebooks: "off"

# The bibliography (book/references.md): sphinxcontrib-bibtex, offline, from this file; chapters
# cite with {cite:p}`key` / {cite:t}`key`.
bibtex_bibfiles:
  - references.bib
bibtex_reference_style: author_year

parse:
  myst_enable_extensions:
    - dollarmath
    - amsmath
    - colon_fence

html:
  use_repository_button: false
  use_issues_button: false
  use_edit_page_button: false
  home_page_in_navbar: true
  # an icon of the book's own: without one, browsers ask for /favicon.ico and log a 404
  favicon: _ext/favicon.svg

launch_buttons:
  notebook_interface: classic
  binderhub_url: ""
  jupyterhub_url: ""
  thebe: false
  colab_url: ""

latex:
  latex_documents:
    targetname: book.tex

sphinx:
  # the `config:` below merges into jupyter-book's own (html_theme_options included)
  recursive_update: true
  # The API reference (book/api.md): autodoc (its pages written into executed/api/ at build
  # time by _ext/repswitch_book.py) + autosummary (the table of modules) + napoleon (numpy
  # docstrings).
  extra_extensions:
    - sphinx.ext.autodoc
    - sphinx.ext.autosummary
    - sphinx.ext.napoleon
  # book/_ext/repswitch_book.py: MathJax on every page (the navigation shows maths), figure
  # captions and anchors from the notebooks' cell metadata, the book's stylesheet.
  local_extensions:
    repswitch_book: _ext
  config:
    # MathJax 3 served from the book itself (npm package `mathjax`, unpacked by `make mathjax`
    # into book/executed/_static/mathjax, copied by Sphinx to _build/html/_static/mathjax).
    html_static_path: ["executed/_static"]
    mathjax_path: mathjax/tex-chtml.js
    # No intersphinx, no remote inventories: the build must be offline.
    intersphinx_mapping: {}
    suppress_warnings: ["mystnb.unknown_mime_type"]
    autosummary_generate: false
    autodoc_member_order: bysource
    # the docstrings' Parameters / Returns sections give the types; signatures stay short
    autodoc_typehints: none
    autodoc_class_signature: separated
    napoleon_google_docstring: false
    napoleon_numpy_docstring: true
    # parameter and return types stay text as written ("(n, n) array, optional"), not links
    napoleon_use_param: false
    napoleon_use_rtype: false
    add_module_names: false
    # a page's contents list its sections (a subpackage's modules), not every documented object:
    # the navigation copies every page's contents on every page
    toc_object_entries: false
    nb_merge_streams: true
    # Markdown the notebooks display (display(Markdown(table))) is parsed as MyST, whose tables
    # and maths CommonMark (the default) does not know: the tables of notebooks 07 and 09.
    nb_render_markdown_format: myst
    # The theme's colour mode for a first visit: without it, pydata-sphinx-theme 0.17 logs a
    # console error ("Got invalid theme mode") on every page until the reader picks one.
    html_context:
      default_mode: light
    # The left navigation lists pages (chapters, API modules), not the objects of the API pages:
    # every page renders the whole navigation, and the API's thousand objects in it would make
    # the book build ten times slower.
    html_theme_options:
      max_navbar_depth: 2
