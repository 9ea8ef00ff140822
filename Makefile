# The two commands of the README. Both create .venv and install hdopt into it first.
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
PIP    := $(PY) -m pip

.PHONY: demo test bench clean

# --no-compile: the packages' bytecode is written as they are first imported, not all at install (10 s)
$(VENV)/.base: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PIP) install --quiet --no-compile -e .
	touch $@

$(VENV)/.test: $(VENV)/.base
	$(PIP) install --quiet --no-compile -e '.[test]'
	touch $@

# the main job: the Pareto optimisation of the seed's design variables (10,000 evaluations) and its report,
# then the analysis of the knee design
demo: $(VENV)/.base
	$(VENV)/bin/hdopt optimise configs/seed_pareto.yaml --out results/seed_pareto $(if $(wildcard results/seed_pareto/checkpoint.pkl),--resume,)
	$(VENV)/bin/hdopt analyse configs/seed_pareto.yaml --out results/seed_pareto/knee $$($(PY) -m hdopt.workflows.knee results/seed_pareto)
	@echo "report: $(CURDIR)/results/seed_pareto/report.html (open it in a browser); the knee design: results/seed_pareto/knee"

# the suite on both cores, a test file a worker (its module fixtures built once): 6 min here, 10 in one process
WORKERS ?= 2
test: $(VENV)/.test
	$(PY) -m pytest -n $(WORKERS) --dist loadfile

bench: $(VENV)/.base
	$(PY) benchmarks/analyse.py
	$(PY) benchmarks/objectives.py
	$(PY) benchmarks/optimise.py
	$(PY) benchmarks/tolerance.py

clean:
	rm -rf $(VENV) results .pytest_cache .hypothesis
