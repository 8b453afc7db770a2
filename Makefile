# One-command set-up: `make test` and `make demo` create or refresh .venv from pinned versions by themselves.
SHELL := /bin/bash
.SHELLFLAGS := -eo pipefail -c
PY ?= python3
VENV := .venv
STAMP := $(VENV)/.installed
PKGS := ros2_ws/src/aliquot_msgs_py ros2_ws/src/aliquot_planner ros2_ws/src/aliquot_delta_driver ros2_ws/src/aliquot_aubo_driver
ENV := source scripts/env.sh &&
PYTEST_ARGS ?=

.PHONY: venv test lint demo zones bench colcon clean

venv: $(STAMP)

# Rebuilt only when the pins or a package's metadata change, so a second `make test` starts at once.
$(STAMP): requirements.txt constraints.txt $(wildcard ros2_ws/src/*/setup.py) $(wildcard ros2_ws/src/*/package.xml)
	@test -x $(VENV)/bin/python || $(PY) -m venv $(VENV)
	@echo "setting up $(VENV) from constraints.txt (about a minute the first time)"
	$(VENV)/bin/python -m pip install --quiet --disable-pip-version-check -r requirements.txt -c constraints.txt 2>&1 \
	  | { grep -v 'is ignored: it is neither a file nor a directory' || true; }
	$(VENV)/bin/python -m pip install --quiet --disable-pip-version-check --no-deps $(foreach p,$(PKGS),-e $(p)) 2>&1 \
	  | { grep -v 'is ignored: it is neither a file nor a directory' || true; }
	@touch $(STAMP)

lint: $(STAMP)
	$(ENV) ruff check ros2_ws/src tests bench docs

zones: $(STAMP)
	$(ENV) aliquot zones build --config config/cell.yaml --out build/zones --if-stale

# The operator panel's browser test needs Debian's chromium and chromium-driver; without them it is skipped, said here.
NO_BROWSER = command -v chromium >/dev/null && command -v chromedriver >/dev/null || echo "make test: no chromium/chromedriver on PATH: the operator panel's BROWSER TEST IS SKIPPED (apt-get install chromium chromium-driver)"

test: lint zones
	@$(NO_BROWSER)
	rc=0; $(ENV) python -m pytest $(PYTEST_ARGS) || rc=$$?; $(NO_BROWSER); exit $$rc

demo: zones
	$(ENV) python -m aliquot_planner.demo

bench: zones
	$(ENV) for b in bench/*.py; do echo "== $$b"; python $$b || exit 1; done

colcon: $(STAMP)
	$(ENV) cd ros2_ws && colcon build --base-paths src

clean:
	rm -rf build ros2_ws/build ros2_ws/install ros2_ws/log
