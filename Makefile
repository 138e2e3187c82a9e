# make run   - set up a virtual environment and reproduce the paper's CSA case study into results/
# make test  - set up the same environment and run the test suite (one worker process per core)
# A rerun of `make run` leaves `git status` clean: the report files are reproducible byte for byte;
# run times, host and Python version go to results/<name>/timings.json, which .gitignore lists.
PYTHON ?= python3
VENV   ?= .venv
PY      = $(VENV)/bin/python
STAMP   = $(VENV)/.installed-$(EXTRAS)
EXTRAS ?= test,dask

.PHONY: run run-all test test-long bench bench-compare clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e ".[$(EXTRAS)]"
	touch $(STAMP)

run: $(STAMP)
	$(VENV)/bin/cdpm-nlp run scenarios/csa.yaml

run-all: $(STAMP)
	$(VENV)/bin/cdpm-nlp run scenarios/csa.yaml
	$(VENV)/bin/cdpm-nlp run scenarios/csb.yaml
	$(VENV)/bin/cdpm-nlp run scenarios/crane4.yaml
	$(VENV)/bin/cdpm-nlp run scenarios/cogiro8.yaml
	$(VENV)/bin/cdpm-nlp run scenarios/planar_rigid4.yaml

test: $(STAMP)
	$(PY) -m pytest -q -n auto

test-long: $(STAMP)
	CDPM_HYPOTHESIS_PROFILE=long $(PY) -m pytest -q -n auto

bench: $(STAMP)
	$(PY) benchmarks/bench.py

# interleaved against an earlier release: make bench-compare BASE=v0.1.0 (a git ref; ROUNDS, FULL=--full)
BASE ?= HEAD~1
bench-compare: $(STAMP)
	d=$$(mktemp -d) && git worktree add --detach -q $$d/base $(BASE) && \
	$(PY) benchmarks/compare.py $$d/base --rounds $${ROUNDS:-2} $(FULL); rc=$$?; \
	git worktree remove --force $$d/base; rm -rf $$d; exit $$rc

clean:
	rm -rf $(VENV) build src/*.egg-info .pytest_cache
