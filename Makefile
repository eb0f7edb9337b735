# Two commands on a fresh machine: `make demo` and `make test`.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test lint docs bench figures clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test,bench,docs]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/brdffit demo

# the docs build runs without -q: with it, mkdocs 1.6 does not count the warnings that
# --strict turns into failures (a broken link passed)
# pytest workers (pytest-xdist): the tests are single-threaded, so one per core; the 15
# slowest tests are listed, so that a run shows which ones set its length
WORKERS ?= 2

test: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/python -m pytest -q -n $(WORKERS) --durations=15
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict

# the documentation site, into site/ (open site/index.html)
docs: $(STAMP)
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict

lint: $(STAMP)
	$(BIN)/ruff check .

bench: $(STAMP)
	$(BIN)/python benchmarks/eval_throughput.py
	$(BIN)/python benchmarks/io_speed.py
	$(BIN)/python benchmarks/fit_speed.py
	$(BIN)/python benchmarks/render_tradeoff.py
	$(BIN)/python benchmarks/tradeoff.py

# docs/images/*.png from real fits (benchmarks/figures.py)
figures: $(STAMP)
	$(BIN)/python benchmarks/figures.py

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache site
