# Two commands set everything up on a fresh machine: `make demo` and `make test`.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: demo test lint bench clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

demo: $(STAMP)
	$(PY) -m bondem.cli demo --out results/demo --force

test: $(STAMP)
	$(PY) -m ruff check src tests benchmarks examples
	$(PY) -m pytest -q tests/test_layout.py  # import cycles, module sizes: seconds, first
	$(PY) -m pytest -q

bench: $(STAMP)
	$(PY) benchmarks/settle2d.py

clean:
	rm -rf $(VENV) results .pytest_cache
