# The two commands of the README. Both create .venv and install hdopt into it first.
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
PIP    := $(PY) -m pip

.PHONY: demo test bench clean

$(VENV)/.base: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PIP) install --quiet --upgrade pip
	$(PIP) install --quiet -e .
	touch $@

$(VENV)/.test: $(VENV)/.base
	$(PIP) install --quiet -e '.[test]'
	touch $@

demo: $(VENV)/.base
	$(VENV)/bin/hdopt analyse configs/seed_base.yaml --out results/seed_base

test: $(VENV)/.test
	$(PY) -m pytest

bench: $(VENV)/.base
	$(PY) benchmarks/analyse.py
	$(PY) benchmarks/objectives.py
	$(PY) benchmarks/optimise.py

clean:
	rm -rf $(VENV) results .pytest_cache .hypothesis
