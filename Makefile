# make run  — the main job, end to end (does its own set-up)
# make test — lint (ruff), type check (mypy on the library) and the whole pytest suite
VENV  := .venv
BIN   := $(VENV)/bin
STAMP := $(VENV)/.setup-stamp
SRC   := $(shell find lipschitz_ctl msg_utils -name '*.py') setup.py setup.cfg package.xml $(wildcard config/*.yaml config/*.xml)

.PHONY: setup run test lint typecheck pytest clean

setup: $(STAMP)

$(STAMP): scripts/setup.sh requirements.txt requirements-ros.txt pyproject.toml $(SRC)
	bash scripts/setup.sh
	touch $(STAMP)

# The NSK Megatorque experiment (Sec. 5.2.3) over the four ROS 2 nodes, lockstep (reproducible):
# bag under bags/, Figures 5.9-5.15 and metrics under out/megatorque, table vs the thesis on stdout.
run: setup
	$(BIN)/lipschitz-ctl run megatorque --mode lockstep --seconds 30 --bag bags --out out/megatorque

lint: setup
	$(BIN)/ruff check lipschitz_ctl msg_utils test benchmarks

typecheck: setup
	$(BIN)/mypy lipschitz_ctl msg_utils

pytest: setup
	bash scripts/pytest.sh

test: lint typecheck pytest

clean:
	rm -rf build install log out .mypy_cache .ruff_cache .pytest_cache
