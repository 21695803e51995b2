# Fresh machine: `make reproduce` (main job) and `make test`; both create .venv from the lock file.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
# One BLAS thread per process: on 2 cores, threaded BLAS makes the small dense matrices of the
# closed loops up to 10x slower (measured); override with `make ... OPENBLAS_NUM_THREADS=2`.
OPENBLAS_NUM_THREADS ?= 1
export OPENBLAS_NUM_THREADS
# Python's default of caching compiled modules in __pycache__ (git-ignored), which every later
# process (pytest worker, notebook kernel, subprocess) reuses, even where the shell turns it off.
unexport PYTHONDONTWRITEBYTECODE

.PHONY: venv reproduce book-html book-check browser install-check mathjax test test-fast bench data clean

venv: $(STAMP)

$(STAMP): pyproject.toml constraints.txt
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -c constraints.txt -e '.[book,test]'
	touch $@

EXEC    := book/executed
JOBS    ?= 2
MATHJAX := $(EXEC)/_static/mathjax/tex-chtml.js

# Main job: every notebooks/NN_*.md -> .ipynb (jupytext pairing) -> papermill into book/executed/
# (working directory book/executed/, per-notebook wall time printed and kept for the status page),
# then jupyter-book build book -W -n --keep-going.  FAST=1 uses each notebook's fast parameters;
# JOBS notebooks run at a time (one kernel each; 2 for a 2-core machine).
reproduce: $(STAMP) $(MATHJAX)
	@start=$$(date +%s); \
	$(VENV)/bin/jupytext --to ipynb notebooks/[0-9][0-9]_*.md && \
	$(VENV)/bin/repswitch book run $(if $(FAST),--fast) -j $(JOBS) --out $(EXEC) && \
	$(VENV)/bin/repswitch book build --out $(EXEC) && \
	echo "make reproduce$(if $(FAST), FAST=1): $$(( $$(date +%s) - start )) s in total"

# The book alone from the notebooks already executed in book/executed/.
book-html: $(STAMP) $(MATHJAX)
	$(VENV)/bin/repswitch book build --out $(EXEC)

# The built book in headless Chromium (tools/book_check.py): on every page, maths rendered, nothing
# wider than the content area, images loaded, internal links and anchors resolved, no console
# error; screenshots of each page in book/_build/screens/.  Run after `make reproduce` (or
# `make book-html`); needs Chromium, chromedriver and selenium (`make browser` installs them).
book-check: $(STAMP)
	$(PY) tools/book_check.py book/_build/html --screens book/_build/screens

# Chromium + chromedriver (Debian packages, apt) and selenium (pinned, tools/browser-requirements.txt).
browser: $(STAMP)
	PY=$(PY) tools/install-browser.sh

# `pip install .` (not editable) into a fresh venv, then every command from a folder outside the
# repository, on explicit paths (tools/check_install.sh).
install-check:
	PYTHON=$(PYTHON) tools/check_install.sh

# MathJax served locally by the book (npm package, cached outside the repository).
mathjax: $(MATHJAX)
$(MATHJAX):
	tools/mathjax.sh $(EXEC)/_static/mathjax

# The whole suite (notebooks with their fast parameters included) on JOBS pytest-xdist workers.
# --dist loadgroup: the tests of the session fixture that executes the notebooks share one
# xdist_group (tests/conftest.py), so the notebooks run once per run, on one worker.
PYTEST := $(VENV)/bin/pytest -q -n $(JOBS) --dist loadgroup
test: $(STAMP)
	$(PYTEST)

# Everything but the notebooks and the checks marked slow.
test-fast: $(STAMP)
	$(PYTEST) -m "not slow and not notebook"

# Benchmarks print their figures, the last line of each is one JSON object (lmi.py takes ~15-30 min).
bench: $(STAMP)
	$(PY) benchmarks/simulate.py
	$(PY) benchmarks/lmi.py
	$(PY) benchmarks/breathing.py

clean:
	rm -rf out book/_build book/executed

# Regenerate the recorded emulator traces in data/ bit for bit (see data/README.md).
data: $(STAMP)
	$(VENV)/bin/repswitch record-traces --out data
