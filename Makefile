# ptcot_opt: the two commands of the README, plus helpers.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-dev

.PHONY: demo test lint bench reproduce clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e ".[dev,distributed,geo,peers]"
	touch $(STAMP)

## make demo: create .venv if needed, install, run the main job on the thesis scenarios
demo: $(STAMP)
	$(BIN)/ptcot compare --suite thesis --out results/thesis

## make test: lint, type-check and run the test suite
test: $(STAMP)
	$(BIN)/ruff check src tests benchmarks
	$(BIN)/mypy src
	$(BIN)/python -m pytest -q -m "not slow" tests; rc=$$?; \
	  if [ $$rc -eq 5 ]; then echo "pytest: no tests collected"; exit 1; fi; exit $$rc

lint: $(STAMP)
	$(BIN)/ruff check src tests benchmarks
	$(BIN)/ruff format --check src tests benchmarks

bench: $(STAMP)
	$(BIN)/ptcot bench --suite detect --out results/bench-detect

clean:
	rm -rf results .pytest_cache .mypy_cache .ruff_cache
