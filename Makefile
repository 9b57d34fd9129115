# Two commands do everything on a fresh machine: `make demo` and `make test`.
PYTHON ?= python3.11
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: demo test browser lint format venv clean

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e ".[test]"
	touch $(STAMP)

venv: $(STAMP)

demo: $(STAMP)
	$(PY) diagrams/contact_logo.py --record results/contact_logo/replay.html

# One worker per core (at most 4), whole files per worker (--dist loadfile): a file's
# module fixtures, most of them simulations, run once. `make test TEST_WORKERS=0` runs in
# this process.
TEST_WORKERS ?= auto

# The numba kernels are compiled into their on-disk cache first, the laws split over the
# cores, so that the workers (and the scripts the tests start) load them.
test: $(STAMP) browser
	$(PY) scripts/precompile.py
	$(PY) -m pytest -q -n $(TEST_WORKERS) --maxprocesses 4 --dist loadfile

# Headless Chromium (Debian `chromium`, ~15 s once, then a no-op) for tests/test_browser.py.
# Where it cannot be installed (no apt-get, not root) the script says why and `make test`
# goes on: the browser tests then fail with the same advice rather than being skipped.
browser:
	@bash scripts/install_chromium.sh || true

lint: $(STAMP)
	$(VENV)/bin/ruff check ns_drake diagrams scripts tests
	$(VENV)/bin/ruff format --check ns_drake diagrams scripts tests

format: $(STAMP)
	$(VENV)/bin/ruff format ns_drake diagrams scripts tests
	$(VENV)/bin/ruff check --fix ns_drake diagrams scripts tests

clean:
	rm -rf $(VENV) results
