# bodydesk: `make run` opens the application, `make test` runs the whole test suite.
# Both do all the set-up themselves (system packages, .venv, the project installed editable).

PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.bodydesk-setup
PYTEST_ARGS ?=

.PHONY: setup run test test-engine lint-imports bench clean

setup: $(STAMP)

$(STAMP): pyproject.toml packaging/system-packages.txt packaging/setup-system.sh
	bash packaging/setup-system.sh
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[test]'
	touch $(STAMP)

run: setup
	$(BIN)/bodydesk

# The whole suite, GUI tests included (pytest-xvfb starts a virtual display by itself).
test: setup
	$(BIN)/lint-imports
	$(BIN)/python -m pytest $(PYTEST_ARGS)

# Engine tests only: no display needed.
test-engine: setup
	$(BIN)/python -m pytest tests/engine $(PYTEST_ARGS)

lint-imports: setup
	$(BIN)/lint-imports

bench: setup
	$(BIN)/bodydesk bench speed
	$(BIN)/bodydesk bench accuracy

clean:
	rm -rf $(VENV) build dist *.egg-info .pytest_cache
