# make run  — the main job, end to end (does its own set-up)
# make test — lint (ruff), type check (mypy on the library), API docs (Sphinx, warnings as errors), pytest
VENV  := .venv
BIN   := $(VENV)/bin
STAMP := $(VENV)/.setup-stamp
SRC   := $(shell find lipschitz_ctl msg_utils -name '*.py') setup.py setup.cfg package.xml $(wildcard config/*.yaml config/*.xml)

.PHONY: setup run test lint typecheck docs pytest dist clean

setup: $(STAMP)

$(STAMP): scripts/setup.sh requirements.txt requirements-ros.txt pyproject.toml $(SRC)
	bash scripts/setup.sh
	touch $(STAMP)

# The NSK Megatorque experiment (Sec. 5.2.3) over the four ROS 2 nodes, lockstep (reproducible):
# bag under bags/, Figures 5.9-5.15 and metrics under out/megatorque, table vs the thesis on stdout.
run: setup
	$(BIN)/lipschitz-ctl run megatorque --mode lockstep --seconds 30 --bag bags --out out/megatorque

lint: setup
	$(BIN)/ruff check lipschitz_ctl msg_utils test benchmarks docs/api

typecheck: setup
	$(BIN)/mypy lipschitz_ctl msg_utils

# API reference (Sphinx + numpydoc) from the docstrings; warnings are errors, -E re-reads every
# docstring so an incremental build cannot hide one.
docs: setup
	$(BIN)/sphinx-build -E -W --keep-going -q -b html docs/api docs/api/_build/html

pytest: setup
	bash scripts/pytest.sh

test: lint typecheck docs pytest

# wheel + sdist for pip users (dist/)
dist: setup
	$(BIN)/python -m build --outdir dist .

clean:
	rm -rf build install log out dist .mypy_cache .ruff_cache .pytest_cache docs/api/_build docs/api/_generated
