# qspirl: one entry point for set-up, pipeline, tests and lock.
# `make paper` and `make test` build .venv from environment.lock on first use.

SHELL := bash
.SHELLFLAGS := -eu -o pipefail -c
.DEFAULT_GOAL := help
.DELETE_ON_ERROR:

PYTHON ?= python3
CORES ?= 2
PYTEST_ARGS ?=

VENV := .venv
VENV_BIN := $(CURDIR)/$(VENV)/bin
LOCK_STAMP := $(VENV)/.lock-installed
STAMP := $(VENV)/.installed
# Rule scripts and shell commands started by Snakemake find the venv's python first.
IN_VENV := PATH="$(VENV_BIN):$$PATH" VIRTUAL_ENV="$(CURDIR)/$(VENV)"

.PHONY: help venv paper smoke test lint bench lock clean-results clean-venv

help: ## List the targets.
	@grep -E '^[a-z.-]+:.*## ' $(MAKEFILE_LIST) | sed -E 's/^([a-z.-]+):.*## /  make \1\t/'

# A changed lock rebuilds the venv from nothing, so no package outlives its removal from the lock.
$(LOCK_STAMP): environment.lock
	rm -rf $(VENV)
	$(PYTHON) -m venv $(VENV)
	$(VENV_BIN)/pip install -r environment.lock
	@if $(VENV_BIN)/pip freeze | grep -i '^nvidia-' >&2; then \
	  echo "error: CUDA packages (nvidia-*) were installed; pip found a CUDA torch instead of the CPU build." >&2; \
	  echo "fix: point pip at an index or folder that holds the CPU build (torch 2.13.0+cpu, e.g. with PIP_FIND_LINKS or PIP_EXTRA_INDEX_URL), then run make again." >&2; \
	  rm -rf $(VENV); exit 1; \
	fi
	touch $@

# A changed pyproject.toml only reinstalls the package itself (entry points, metadata).
$(STAMP): $(LOCK_STAMP) pyproject.toml
	$(VENV_BIN)/pip install --no-deps -e .
	touch $@

venv: $(STAMP) ## Build .venv from environment.lock (only if missing or out of date).

paper: $(STAMP) ## Run the default pipeline (snakemake --cores 2, default profile/config).
	$(IN_VENV) $(VENV_BIN)/snakemake --cores $(CORES)

smoke: $(STAMP) ## Run the pipeline on the small smoke configuration.
	$(IN_VENV) $(VENV_BIN)/snakemake --cores $(CORES) --configfile config/smoke.yaml

test: $(STAMP) ## Run the test suite (fails when no tests are collected).
	@status=0; $(IN_VENV) $(VENV_BIN)/python -m pytest $(PYTEST_ARGS) || status=$$?; \
	if [ $$status -eq 5 ]; then \
	  echo "error: no tests ran (pytest exit 5): tests/ holds none, or PYTEST_ARGS selected none." >&2; \
	fi; \
	exit $$status

lint: $(STAMP) ## Lint the workflow (snakemake --lint, snakefmt --check).
	$(IN_VENV) $(VENV_BIN)/snakemake --lint
	$(IN_VENV) $(VENV_BIN)/snakefmt --check Snakefile workflow/

bench: $(STAMP) ## Run every benchmarks/*.py.
	@shopt -s nullglob; scripts=(benchmarks/*.py); \
	if [ $${#scripts[@]} -eq 0 ]; then echo "error: no benchmarks/*.py to run." >&2; exit 1; fi; \
	for script in "$${scripts[@]}"; do \
	  echo "== $$script"; $(IN_VENV) $(VENV_BIN)/python "$$script"; \
	done

# Resolves pyproject.toml with every extra (workflow, hardware, reference, dev) in a scratch venv,
# so the lock pins the library, the pipeline and the tests alike; CPU torch only.
# --all keeps setuptools (a runtime dependency of torch) pinned; pip itself stays out.
lock: ## Regenerate environment.lock from pyproject.toml.
	@scratch=$$(mktemp -d); trap 'rm -rf "$$scratch"' EXIT; \
	$(PYTHON) -m venv "$$scratch/venv"; \
	"$$scratch/venv/bin/pip" install -e '.[workflow,hardware,reference,dev]'; \
	"$$scratch/venv/bin/pip" freeze --all --exclude-editable \
	  | { grep -v '^pip==' || true; } \
	  | sed -E 's/^(torch==[^+]+)\+cpu$$/\1/' > "$$scratch/environment.lock"; \
	if grep -qi '^nvidia-' "$$scratch/environment.lock"; then \
	  echo "error: the resolved lock contains nvidia-* packages; torch must be the CPU build." >&2; \
	  grep -i '^nvidia-' "$$scratch/environment.lock" >&2; exit 1; \
	fi; \
	cp "$$scratch/environment.lock" environment.lock.tmp; mv environment.lock.tmp environment.lock; \
	echo "environment.lock: $$(wc -l < environment.lock) packages"

clean-results: ## Delete everything under results/ except results/README.md.
	find results -mindepth 1 -maxdepth 1 ! -name README.md -exec rm -rf {} +

clean-venv: ## Delete .venv (the next target that needs it rebuilds it).
	rm -rf $(VENV)
