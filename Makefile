# The two commands of a fresh machine: `make run` (the main job) and `make test` (the tests).
# Both first run scripts/setup.sh (system libraries, .venv with the pinned stack; idempotent).
VENV := .venv/bin
export PATH := $(CURDIR)/$(VENV):$(PATH)

.PHONY: setup run test test-all batch dashboard ci

setup:
	bash scripts/setup.sh

## run: every DVC stage of the embedded default (profile in params.yaml) through `dvc repro`
run: setup
	$(VENV)/dvc repro

# importlib mode: test files of one name in two folders (tests/robot/test_config.py and
# tests/test_config.py) would otherwise clash when the whole suite is collected
PYTEST := $(VENV)/pytest --import-mode=importlib

## test: the default test run (tests marked slow excluded)
test: setup
	$(PYTEST) -m "not slow"

## test-all: every test, slow ones included
test-all: setup
	$(PYTEST)

## batch: the same corpus through every existing stage as one Prefect batch flow
batch: setup
	$(VENV)/psag batch

## dashboard: a local Prefect server (UI on http://127.0.0.1:4200) that this checkout's runs report to
dashboard: setup
	$(VENV)/psag dashboard

ci:
	bash .ci/run
