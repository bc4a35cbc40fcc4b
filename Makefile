# The two supported commands (see README): `make demo` and `make test`.
# Both create .venv on first use and install into it from the lock file (constraints.txt,
# remade by `make lock`); the top-level packages have generic names (`robot`, `bridge`),
# so the venv is the supported install.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
LOCK   := constraints.txt

.PHONY: demo test lint lock clean

# PIP_CONSTRAINT also holds for the build backend pip sets up for the editable install
$(STAMP): pyproject.toml $(LOCK)
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	PIP_CONSTRAINT=$(CURDIR)/$(LOCK) $(BIN)/python -m pip install --quiet --upgrade pip
	PIP_CONSTRAINT=$(CURDIR)/$(LOCK) $(BIN)/python -m pip install --quiet -e '.[test]'
	@touch $(STAMP)

demo: $(STAMP)
	$(BIN)/gesturearm teleop --out out/teleop

# The default models ship in perception/models/; `gesturearm models` loads them into the
# tests' cache, training only those the shipped ones do not cover (after a format change),
# once, in parallel (tests that need them would otherwise train the same one on two
# workers at once). CPU-bound tests then run on every core (pytest-xdist; a test file is
# one group, so module fixtures are built once, unless a test names its own group; the
# long groups go out first, in tests/conftest.py's order, not xdist's most-tests-first);
# the ones that time processes and networks on the wall clock (marked
# serial) run afterwards on an otherwise idle machine.
test: $(STAMP) lint
	GESTUREARM_CACHE=$${GESTUREARM_CACHE:-$(CURDIR)/.pytest_cache/gesturearm} $(BIN)/gesturearm models
	$(BIN)/python -m pytest -q -n auto --dist loadgroup --no-loadscope-reorder -m "not serial"
	$(BIN)/python -m pytest -q -m serial

lint: $(STAMP)
	$(BIN)/ruff check .

# Refresh the lock: resolve pyproject.toml's ranges afresh in a scratch venv and pin what
# it installed (pip, setuptools and wheel included).
lock:
	rm -rf .lock-venv
	$(PYTHON) -m venv .lock-venv
	.lock-venv/bin/python -m pip install --quiet --upgrade pip setuptools wheel
	.lock-venv/bin/python -m pip install --quiet -e '.[test,dev]'
	( echo "# The lock: what \`make demo\` / \`make test\` install (made by \`make lock\` from pyproject.toml)."; \
	  .lock-venv/bin/python -m pip freeze --all --exclude-editable ) > $(LOCK)
	rm -rf .lock-venv

clean:
	rm -rf out .pytest_cache
