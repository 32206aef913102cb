# rllab3: every target sets up what it needs: a project .venv synced from the committed lockfile
# uv.lock (exact versions and hashes, torch the 2.13.0 CPU build) by uv, itself pinned with its
# hashes in tools/uv.txt and installed into .tools/. `uv sync --locked` refuses a lock that
# pyproject.toml has moved away from: `make lock` updates it (docs/guides/install.md).
PYTHON ?= python3.11
VENV   := .venv
PY     := $(VENV)/bin/python
TOOLS  := .tools
UV     := $(TOOLS)/bin/uv
ARGS   ?=
# the extras `make setup` / `make run` install besides the core, e.g. EXTRAS="tracking tune";
# `make test` installs every extra and the test tools.
EXTRAS ?=
export UV_PYTHON := $(PYTHON)
# uv installs no bytecode (pip did); Python writes it at first import, unless this is set,
# when every process would compile torch's modules again (a 1-episode run: 30 s instead of 4 s).
unexport PYTHONDONTWRITEBYTECODE
export UV_PYTHON_DOWNLOADS := never
SYNC      := $(UV) sync --locked --quiet
WITH      := $(foreach extra,$(EXTRAS),--extra $(extra))

.PHONY: setup setup-core setup-all setup-test setup-docs docs lock lock-upgrade lock-check run test test-slow test-all \
	test-slurm slurm-up slurm-down lint format bench report reproduce ablations envs clean help

help:  ## list the targets
	@grep -E '^[a-z-]+:.*## ' $(MAKEFILE_LIST) | awk -F':.*## ' '{printf "  make %-12s %s\n", $$1, $$2}'

$(UV): tools/uv.txt
	@command -v $(PYTHON) >/dev/null 2>&1 || { echo "need $(PYTHON) (Python 3.11) on PATH"; exit 1; }
	$(PYTHON) -m venv $(TOOLS)
	PIP_CONFIG_FILE=/dev/null $(TOOLS)/bin/pip install --quiet --disable-pip-version-check \
		--require-hashes -r tools/uv.txt
	@touch $(UV)

# setup is exact (removes what the lock and EXTRAS do not name); run and test only add what
# they need (--inexact), so that alternating them does not reinstall anything.
setup: $(UV)  ## .venv exactly as uv.lock has it: the core, plus EXTRAS="tracking tune zoo mujoco ..." (docs/guides/install.md)
	$(SYNC) $(WITH)

setup-core: $(UV)
	$(SYNC) --inexact $(WITH)

setup-all: $(UV)
	$(SYNC) --inexact --all-extras

setup-test: $(UV)
	$(SYNC) --inexact --all-extras --group test

setup-docs: $(UV)
	$(SYNC) --inexact --group docs

docs: setup-docs  ## the documentation site -> docs/_build/html (Sphinx; a warning fails the build)
	$(VENV)/bin/sphinx-build -E -W --keep-going -q -b html docs docs/_build/html
	@echo "docs: docs/_build/html/index.html"

lock: $(UV)  ## update uv.lock after a change to pyproject.toml (keeps every other pin)
	$(UV) lock

lock-upgrade: $(UV)  ## move every pin in uv.lock to the newest release pyproject.toml allows
	$(UV) lock --upgrade

lock-check: $(UV)  ## fail when uv.lock is not current with pyproject.toml (CI runs it)
	$(UV) lock --check

run: setup-core  ## train the default experiment (REINFORCE, constant baseline b=20, seed 0) and test it
	$(PY) -m rllab3 $(ARGS)

# The suite runs on every core (pytest-xdist): each test works in its own tmp_path, and most
# of its time is single-threaded CLI subprocesses. --dist loadgroup: tests sharing a module
# fixture go to one worker (tests/conftest.py), which then runs the fixture once.
test: setup-test  ## the test suite without the slow tests, on every core
	$(PY) -m pytest -m "not slow and not slurm" -q -n auto --dist loadgroup $(ARGS)

test-slow: setup-test  ## only the slow tests (submitit signals, sweep resume, the quick study), one at a time
	$(PY) -m pytest -m "slow and not slurm" -q $(ARGS)

test-all: setup-test  ## every test, slow ones included (not the SLURM ones: make test-slurm)
	$(PY) -m pytest -m "not slurm" -q -n auto --dist loadgroup $(ARGS)

# ----------------------------------------------------------------------------- SLURM
# A one-node SLURM cluster on this machine (scripts/slurm-local.sh, docs/guides/slurm.md): Debian's
# slurm-wlm, slurmdbd, munge and MariaDB, everything under SLURM_LOCAL_DIR; the tests marked
# slurm submit through it (hydra/launcher=slurm) and skip, saying why, where it is not up.
SLURM_LOCAL_DIR ?= $(CURDIR)/outputs/slurm
export SLURM_LOCAL_DIR
SLURM_ENV := SLURM_CONF=$${SLURM_CONF:-$(SLURM_LOCAL_DIR)/slurm.conf}

slurm-up:  ## start the one-node SLURM cluster (installs slurm-wlm, munge, MariaDB if missing; root)
	scripts/slurm-local.sh up

slurm-down:  ## stop it (its files stay in SLURM_LOCAL_DIR)
	scripts/slurm-local.sh down

# sinfo and the jobs' sacct states after the tests, for the log.
test-slurm: setup-test  ## the SLURM tests against the cluster of make slurm-up, one at a time
	@start=$$(date +%Y-%m-%dT%H:%M:%S); export $(SLURM_ENV); status=0; \
	$(PY) -m pytest -m slurm -q -rs $(ARGS) || status=$$?; \
	echo "--- sinfo"; sinfo 2>&1 || true; \
	echo "--- sacct: the jobs since $$start"; \
	sacct -X -S $$start --format=JobID,JobName,State,Elapsed,ExitCode 2>&1 || true; \
	exit $$status

lint: setup-test  ## ruff lint and format check
	$(VENV)/bin/ruff check src tests benchmarks
	$(VENV)/bin/ruff format --check src tests benchmarks

format: setup-test  ## apply ruff's fixes and formatting
	$(VENV)/bin/ruff check --fix src tests benchmarks
	$(VENV)/bin/ruff format src tests benchmarks

bench: setup-all  ## speed ratios against plain references -> benchmarks/results.md (ARGS=--quick)
	$(PY) benchmarks/run_all.py $(ARGS)

# ----------------------------------------------------------------------------- the study
# make reproduce: the study's 100 runs (experiments/study.yaml + study_seeds.yaml), then their report;
# QUICK=1: the same grid on smoke-test budgets (experiments/quick.yaml), a couple of minutes.
# LAUNCHER=vectorized (the default) trains the REINFORCE seeds of each cell together, one group per
# process, and the other jobs one per process, on every core (rllab3's launcher); LAUNCHER=joblib runs
# every job in its own process (hydra-joblib-launcher,
# in the dev and cluster extras); LAUNCHER=basic runs them one after another.
# SAC_BACKEND=sbx (the default) runs the SAC cell through sbx (JAX, about 2x SB3's steps/s, the
# same returns; experiments/study.yaml); SAC_BACKEND=sb3 through Stable-Baselines3 as the lab did
# (experiments/study_sb3.yaml, about twice the wall time). QUICK=1 always uses the study's grid.
LAUNCHER    ?= vectorized
SAC_BACKEND ?= sbx
ifeq ($(filter $(SAC_BACKEND),sbx sb3),)
$(error SAC_BACKEND: got '$(SAC_BACKEND)', expected sbx or sb3)
endif
EXPERIMENT := $(if $(filter 1 yes true,$(QUICK)),quick,$(if $(filter sb3,$(SAC_BACKEND)),study_sb3,study))
ifndef SWEEP_DIR
SWEEP_DIR  := outputs/multirun/$(EXPERIMENT)/$(shell date +%Y-%m-%d_%H-%M-%S)
endif
REPORT_DIR ?= outputs/report/$(EXPERIMENT)

report: setup-core  ## Tables 1-4, Figures 1-5 and report.md from outputs/ (ARGS="ROOT --out DIR")
	$(PY) -m rllab3.report $(ARGS)

# The study is two sweeps into one directory: experiments/study.yaml (every cell x seeds 0-9),
# then experiments/study_seeds.yaml (REINFORCE's cells x seeds 10-19): Table 1 from 20 seeds,
# Table 2 from 10 (Hydra's basic sweeper runs a product, so "20 of these, 10 of those" is two).
MORE_SEEDS := $(if $(filter quick,$(EXPERIMENT)),,$(PY) -m rllab3 -m +experiment=study_seeds \
	experiment_name=$(EXPERIMENT) hydra/launcher=$(LAUNCHER) hydra.sweep.dir=$(SWEEP_DIR) $(ARGS) &&)

reproduce: setup-all  ## the whole study (Table 1: 20 seeds, Table 2: 10), then its report; QUICK=1: tiny budgets
	@echo "reproduce: experiment=$(EXPERIMENT) launcher=$(LAUNCHER) -> $(SWEEP_DIR)"
	@start=$$(date +%s); \
	$(PY) -m rllab3 -m +experiment=$(EXPERIMENT) hydra/launcher=$(LAUNCHER) \
		hydra.sweep.dir=$(SWEEP_DIR) $(ARGS) && \
	$(MORE_SEEDS) \
	$(PY) -m rllab3.report $(SWEEP_DIR) --out $(REPORT_DIR) && \
	echo "reproduce: $(EXPERIMENT) took $$(( $$(date +%s) - start )) s on $$(nproc) CPUs" \
		"($(LAUNCHER) launcher); report: $(REPORT_DIR)/report.md"

# make ablations: each of the lab's choices against its alternative (experiments/ablation_*.yaml:
# the study's cells x seeds 0-9 with one factor changed), one sweep per factor under ABL_DIR, then
# the study's report again with the ablations table and "What drives the lab's numbers". The
# lab's setting of each cell is the study's runs: STUDY_DIR (default: the newest study sweep).
ABLATIONS ?= std truncation model force
ABL_DIR   ?= outputs/multirun/ablations/$(shell date +%Y-%m-%d_%H-%M-%S)
STUDY_DIR ?= $(patsubst %/,%,$(lastword $(sort $(wildcard outputs/multirun/study/*/))))

ablations: setup-all  ## the four ablations (10 seeds per cell), then the study's report with them
	@test -n "$(STUDY_DIR)" || { echo "ablations: no study under outputs/multirun/study/;" \
		"run make reproduce first, or name it: make ablations STUDY_DIR=..."; exit 2; }
	@echo "ablations: $(ABLATIONS) -> $(ABL_DIR) (the lab's settings: $(STUDY_DIR))"
	@start=$$(date +%s); \
	for factor in $(ABLATIONS); do \
		$(PY) -m rllab3 -m +experiment=ablation_$$factor hydra/launcher=$(LAUNCHER) \
			hydra.sweep.dir=$(ABL_DIR)/$$factor $(ARGS) || exit $$?; \
	done && \
	$(PY) -m rllab3.report $(STUDY_DIR) --ablations $(ABL_DIR) --out $(REPORT_DIR) && \
	echo "ablations took $$(( $$(date +%s) - start )) s on $$(nproc) CPUs; report: $(REPORT_DIR)/report.md"

# make envs: the new envs (experiments/envs.yaml: 85 runs, rl-zoo's settings for PPO/SAC/DQN,
# REINFORCE with each baseline on three gymnasium envs; about an hour on 2 cores), then its report.
ENVS_DIR ?= outputs/multirun/envs/$(shell date +%Y-%m-%d_%H-%M-%S)

envs: setup-all  ## the envs experiment (5 seeds per cell, conf/cell/envs/), then its report
	$(PY) -m rllab3 -m +experiment=envs hydra/launcher=$(LAUNCHER) hydra.sweep.dir=$(ENVS_DIR) $(ARGS) && \
	$(PY) -m rllab3.report $(ENVS_DIR) --out outputs/report/envs

clean:  ## remove the venv and caches (not outputs/)
	rm -rf $(VENV) $(TOOLS) docs/_build .pytest_cache .ruff_cache build dist src/*.egg-info
