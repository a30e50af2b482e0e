# nlg-sim: two commands for a user (README): `make demo` and `make test`.
# Every target that can start a ROS 2 node keeps DDS on this machine
# (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST) and uses a ROS_DOMAIN_ID of its own (1..101, from the
# shell's pid unless ROS_DOMAIN_ID is already set), so parallel runs do not cross.
SHELL := /bin/bash
# not `python -m pytest`: that puts the repo root on sys.path, where the directory nlg_sim_pkg/
# (the ament package root) shadows the installed Python package nlg_sim_pkg as a namespace package.
PY := .venv/bin/python
ROS_ENV = export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST ROS_DOMAIN_ID=$${ROS_DOMAIN_ID:-$$(( $$$$ % 101 + 1 ))} PYTHONDONTWRITEBYTECODE=1

.PHONY: setup test lint bench demo

## setup: .venv with the pinned dependencies, nlg_msgs and nlg_sim_pkg (quick when up to date)
setup:
	@bash scripts/setup.sh

## test: set-up, then lint (ruff, rules in ruff.toml), then the whole test suite (pytest options: pytest.ini; extra: PYTEST_ARGS=...)
test: setup lint
	@$(ROS_ENV); echo "test: ROS_DOMAIN_ID=$$ROS_DOMAIN_ID, discovery LOCALHOST"; \
	  .venv/bin/pytest tests $(PYTEST_ARGS)

## lint: ruff over the whole tree (needs the set-up)
lint: setup
	@.venv/bin/ruff check --quiet . && echo "lint: ruff clean"

## demo: set-up, then nlg-demo (free-play gear, smooth runway, 20 -> 300 km/h; Ctrl-C stops it; extra: DEMO_ARGS=...)
demo: setup
	@$(ROS_ENV); .venv/bin/nlg-demo $(DEMO_ARGS)

## bench: set-up, then every bench/*.py
bench: setup
	@$(ROS_ENV); shopt -s nullglob; ran=0; \
	  for b in bench/*.py; do echo "bench: $$b"; $(PY) "$$b" || exit 1; ran=$$((ran + 1)); done; \
	  echo "bench: ran $$ran script(s)"
