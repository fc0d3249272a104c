# Two-command quickstart: `make report` and `make test` each set up first (idempotent).
VENV   ?= .venv
PYTHON ?= python3
PY      = $(VENV)/bin/python
STAMP   = $(VENV)/.installed-stamp

.PHONY: setup report test test-fast lint bench docs clean

setup: $(STAMP)
	@bash tools/install-ipopt.sh

$(STAMP): pyproject.toml
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --disable-pip-version-check -e '.[test]'
	@touch $(STAMP)

report: setup
	$(VENV)/bin/sizing report

test: setup
	@bash tools/install-chromium.sh
	$(VENV)/bin/pytest -q --durations=15

lint: setup
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .

test-fast: setup
	$(VENV)/bin/pytest -q -m "not slow"

docs: setup
	$(PY) -m pip install -q --disable-pip-version-check -e '.[test,docs]'
	$(VENV)/bin/sphinx-build -W --keep-going -q -b html docs docs/_build/html
	@echo "docs: docs/_build/html/index.html"

bench: setup
	$(PY) -m pip install -q --disable-pip-version-check -e '.[test,bench]'
	$(PY) bench/run.py

clean:
	rm -rf $(VENV) tools/bin docs/_build docs/generated
