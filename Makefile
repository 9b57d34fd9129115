# Two commands do everything on a fresh machine: `make demo` and `make test`.
PYTHON ?= python3.11
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: demo test lint format venv clean

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e ".[test]"
	touch $(STAMP)

venv: $(STAMP)

demo: $(STAMP)
	$(PY) diagrams/station_demo.py --record results/station_demo/replay.html

test: $(STAMP)
	$(PY) -m pytest -q

lint: $(STAMP)
	$(VENV)/bin/ruff check ns_drake diagrams scripts tests
	$(VENV)/bin/ruff format --check ns_drake diagrams scripts tests

format: $(STAMP)
	$(VENV)/bin/ruff format ns_drake diagrams scripts tests
	$(VENV)/bin/ruff check --fix ns_drake diagrams scripts tests

clean:
	rm -rf $(VENV) results
