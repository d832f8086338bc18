# The two set-up commands of the README:
#   make demo   - create .venv, install rimless with everything it uses, run `rimless demo`
#   make test   - install the test extras (and the system packages the tests use), then
#                 ruff, mypy --strict and the whole pytest suite. `.ci/run` calls exactly this.
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV   ?= .venv
BIN    := $(VENV)/bin
DEMO_OUT ?= rimless-demo

.PHONY: demo test lint typecheck pytest bench ceiling clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(VENV)/.installed-all: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e '.[all]'
	touch $@

$(VENV)/.installed-test: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $@ $(VENV)/.installed-all

demo: $(VENV)/.installed-all
	bash scripts/ensure-system-deps.sh render
	$(BIN)/rimless demo --out $(DEMO_OUT) --force

test: $(VENV)/.installed-test
	bash scripts/ensure-system-deps.sh render browser
	$(BIN)/ruff check src tests $(wildcard benchmarks)
	$(BIN)/ruff format --check src tests $(wildcard benchmarks)
	$(BIN)/mypy
	$(BIN)/python -m pytest -n 2 -q

bench: $(VENV)/.installed-all
	$(BIN)/rimless bench

ceiling: $(VENV)/.installed-test
	$(BIN)/python benchmarks/ceiling.py

clean:
	rm -rf $(VENV) .mypy_cache .ruff_cache .pytest_cache .hypothesis $(DEMO_OUT)
