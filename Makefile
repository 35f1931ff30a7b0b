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

.PHONY: help venv paper smoke report-notice results-page test golden golden-digests lint bench lock clean-results clean-venv

help: ## List the targets.
	@grep -E '^[a-z.-]+:.*## ' $(MAKEFILE_LIST) | sed -E 's/^([a-z.-]+):.*## /  make \1\t/'

# A changed lock rebuilds the venv from nothing, so no package outlives its removal from the lock.
# The lock pins torch by version only: pip takes the CPU build where one is on offer (an index or
# find-links folder with torch 2.13.0+cpu), else the CUDA build with its nvidia-* packages; both
# run the pipeline on the CPU. The next step says which one it got, and artefacts record it.
$(LOCK_STAMP): environment.lock
	rm -rf $(VENV)
	$(PYTHON) -m venv $(VENV)
	$(VENV_BIN)/pip install -r environment.lock
	touch $@

# A changed pyproject.toml only reinstalls the package itself (entry points, metadata).
$(STAMP): $(LOCK_STAMP) pyproject.toml
	$(VENV_BIN)/pip install --no-deps -e .
	@$(VENV_BIN)/python -c 'from qspirl.artefacts import torch_build, torch_notice; print(torch_notice(torch_build()))'
	touch $@

venv: $(STAMP) ## Build .venv from environment.lock (only if missing or out of date).

paper: $(STAMP) ## Run the default pipeline (snakemake --cores 2, default profile/config).
	$(IN_VENV) $(VENV_BIN)/snakemake --cores $(CORES)
	@$(MAKE) --no-print-directory report-notice

smoke: $(STAMP) ## Run the pipeline on the small smoke configuration.
	$(IN_VENV) $(VENV_BIN)/snakemake --cores $(CORES) --configfile config/smoke.yaml
	@$(MAKE) --no-print-directory report-notice

# The last line of `make paper`: where the report is, or that no TeX engine built its PDF and the
# one command that installs one (the report rule compiles it when latexmk or tectonic is on PATH).
REPORT ?= results/paper/report
TEX_INSTALL := sudo apt-get install latexmk texlive-latex-recommended texlive-latex-extra
report-notice:
	@if [ -f $(REPORT).pdf ] && [ ! $(REPORT).tex -nt $(REPORT).pdf ]; then \
	  echo "report: $(REPORT).pdf"; \
	elif [ -f $(REPORT).tex ]; then \
	  echo "report: $(REPORT).tex; no TeX engine (latexmk or tectonic) was found to build $(REPORT).pdf:" \
	    "install one with '$(TEX_INSTALL)' and rerun make paper"; \
	else \
	  echo "report: none written ($(REPORT).tex is missing; see results/logs/report/)"; \
	fi

test: $(STAMP) ## Run the test suite (fails when no tests are collected).
	@status=0; $(IN_VENV) $(VENV_BIN)/python -m pytest $(PYTEST_ARGS) || status=$$?; \
	if [ $$status -eq 5 ]; then \
	  echo "error: no tests ran (pytest exit 5): tests/ holds none, or PYTEST_ARGS selected none." >&2; \
	fi; \
	exit $$status

# docs/results.md and its figures, written from a finished run's results/ (every number from its tables).
results-page: $(STAMP) ## Write docs/results.md (and the README's headline table) from the results of `make paper`.
	$(IN_VENV) $(VENV_BIN)/python -m qspirl.report.results_page results docs/results.md --readme README.md

golden: $(STAMP) ## Run the golden tests: this machine trains the same bits as tests/golden/digests.json.
	$(IN_VENV) $(VENV_BIN)/python -m pytest -m golden tests/test_golden.py

golden-digests: $(STAMP) ## Rewrite tests/golden/digests.json (only for an intended change of the numbers).
	$(IN_VENV) $(VENV_BIN)/python tests/golden/compute.py --write

# Every check runs, and the target fails if any did: the workflow's (snakemake --lint, snakefmt
# for the Snakefile and workflow/rules) and the Python files' (ruff, configured in pyproject.toml).
lint: $(STAMP) ## Lint: snakemake --lint, snakefmt --check, ruff check, ruff format --check.
	@status=0; \
	for check in "snakemake --lint" "snakefmt --check Snakefile workflow/" "ruff check ." "ruff format --check ."; do \
	  echo "== $$check"; $(IN_VENV) $(VENV_BIN)/$$check || status=1; \
	done; \
	exit $$status

bench: $(STAMP) ## Run every benchmarks/*.py.
	@shopt -s nullglob; scripts=(benchmarks/*.py); \
	if [ $${#scripts[@]} -eq 0 ]; then echo "error: no benchmarks/*.py to run." >&2; exit 1; fi; \
	for script in "$${scripts[@]}"; do \
	  echo "== $$script"; $(IN_VENV) $(VENV_BIN)/python "$$script"; \
	done

# Resolves pyproject.toml with every extra (workflow, hardware, reference, dev) in a scratch venv,
# so the lock pins the library, the pipeline and the tests alike. torch is pinned by version alone
# (its local tag, +cpu or +cu..., dropped) and the CUDA build's own packages (nvidia-*, cuda-*,
# triton) are left out, so the lock installs either build (see $(LOCK_STAMP)).
# --all keeps setuptools (a runtime dependency of torch) pinned; pip itself stays out.
lock: ## Regenerate environment.lock from pyproject.toml.
	@scratch=$$(mktemp -d); trap 'rm -rf "$$scratch"' EXIT; \
	$(PYTHON) -m venv "$$scratch/venv"; \
	"$$scratch/venv/bin/pip" install -e '.[workflow,hardware,reference,video,dev]'; \
	"$$scratch/venv/bin/pip" freeze --all --exclude-editable \
	  | { grep -v -i -E '^(pip|triton)==|^(nvidia|cuda)-' || true; } \
	  | sed -E 's/^(torch==[^+]+)\+.*$$/\1/' > "$$scratch/environment.lock"; \
	cp "$$scratch/environment.lock" environment.lock.tmp; mv environment.lock.tmp environment.lock; \
	echo "environment.lock: $$(wc -l < environment.lock) packages"

clean-results: ## Delete everything under results/ except results/README.md.
	find results -mindepth 1 -maxdepth 1 ! -name README.md -exec rm -rf {} +

clean-venv: ## Delete .venv (the next target that needs it rebuilds it).
	rm -rf $(VENV)
