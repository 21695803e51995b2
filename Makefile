# Fresh machine: `make reproduce` (main job) and `make test`; both create .venv from the lock file.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: venv reproduce test bench data clean

venv: $(STAMP)

$(STAMP): pyproject.toml constraints.txt
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -c constraints.txt -e '.[book,test]'
	touch $@

# Until the notebooks land: the scenarios of Figs. 2, 5, 11 and 12 through the CLI.
reproduce: $(STAMP)
	mkdir -p out
	$(VENV)/bin/repswitch simulate --scheme prc       --scenario fig2  --out out/fig2.csv
	for d in -0.3 0 0.3; do $(VENV)/bin/repswitch simulate --scheme feedback --scenario fig5 --delta $$d --out out/fig5_delta$$d.csv; done
	$(VENV)/bin/repswitch simulate --scheme switching --scenario fig11 --delta 0   --out out/fig11.csv
	$(VENV)/bin/repswitch simulate --scheme switching --scenario fig12 --delta 0.3 --out out/fig12.csv

test: $(STAMP)
	$(VENV)/bin/pytest -q

bench: $(STAMP)
	$(PY) benchmarks/simulate.py

clean:
	rm -rf out book/_build book/executed

# Regenerate the recorded emulator traces in data/ bit for bit (see data/README.md).
data: $(STAMP)
	$(VENV)/bin/repswitch record-traces --out data
