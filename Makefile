# Two commands set everything up on a fresh machine: `make demo` and `make test`.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: demo test docs fuzz lint bench clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

demo: $(STAMP)
	$(PY) -m bondem.cli demo --out results/demo --force

test: $(STAMP)
	$(PY) -m ruff check src tests benchmarks examples docs
	$(PY) -m pytest -q tests/test_layout.py  # import cycles, module sizes: seconds, first
	$(PY) -m pytest -q  # tests/test_docs.py: the docs' snippets, docstrings, the site's build

# the documentation site, offline, every warning an error: docs/_build/html/index.html
docs: $(STAMP)
	$(PY) -m sphinx -W --keep-going -b html docs docs/_build/html -q

# new random draws of the fuzz tests (make test replays fixed ones): BONDEM_FUZZ_SCALE x cases
fuzz: $(STAMP)
	BONDEM_HYPOTHESIS_PROFILE=fuzz BONDEM_FUZZ_SCALE=$${BONDEM_FUZZ_SCALE:-5} \
		$(PY) -m pytest -q tests/reliability/test_fuzz.py

bench: $(STAMP)
	$(PY) benchmarks/settle2d.py

clean:
	rm -rf $(VENV) results .pytest_cache docs/_build docs/reference/api docs/reference/generated
