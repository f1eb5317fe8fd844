# The two commands of the README: `make demo` and `make test`. Both create .venv when it is
# missing or older than pyproject.toml (a stamp file), so a second call is fast. `make docs` builds the
# documentation site into site/ with warnings as errors (its tools have a stamp of their own).
PYTHON ?= python3
VENV := .venv
STAMP := $(VENV)/.installed
DOCS_STAMP := $(VENV)/.installed-docs
BIN := $(VENV)/bin
DEMO ?=
DEMOS ?=  # empty: every demo

export RERUN_ANALYTICS := 0

.PHONY: demo test docs lint format bench screenshots clean-venv

$(STAMP): pyproject.toml
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	@touch $(STAMP)

demo: $(STAMP)
	$(BIN)/rmptree demo $(DEMO)

test: $(STAMP)
	$(BIN)/python -m pytest

$(DOCS_STAMP): $(STAMP)
	$(BIN)/python -m pip install --quiet -e '.[docs]'
	@touch $(DOCS_STAMP)

docs: $(DOCS_STAMP)
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict

lint: $(STAMP)
	$(BIN)/ruff check rmptree tests examples
	$(BIN)/ruff format --check rmptree tests examples

format: $(STAMP)
	$(BIN)/ruff format rmptree tests examples
	$(BIN)/ruff check --fix rmptree tests examples

bench: $(STAMP)
	$(BIN)/rmptree bench core
	$(BIN)/rmptree bench robot
	$(BIN)/rmptree bench world
	$(BIN)/rmptree bench record

# The README's demo pictures (examples/screenshots/*.png): the viewer run headless; needs a Vulkan driver.
screenshots: $(STAMP)
	$(BIN)/python -m rmptree.record.screenshot $(DEMOS)

clean-venv:
	rm -rf $(VENV)
