# Fresh machine: `make demo` and `make test` create .venv and install the pins.
PYTHON ?= python3.11
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
# Snakemake with its SLURM executor, for `--profile profiles/slurm` (requirements-slurm.lock)
SLURM_VENV  := .venv-slurm
SLURM_STAMP := $(SLURM_VENV)/.installed
CORES  ?= all
export ORBSFM_REFERENCE_DIR ?= $(abspath ../shared/reference)
# rules call `orbsfm`: the venv's bin comes first, activated or not
export PATH := $(abspath $(BIN)):$(PATH)
# every job and test process imports torch: let Python keep the bytecode it compiles (below, at test)
unexport PYTHONDONTWRITEBYTECODE

.PHONY: venv slurm-venv allocator demo all test test-fast lint bench clean

venv: $(STAMP)

slurm-venv: $(SLURM_STAMP)

$(SLURM_STAMP): requirements-slurm.lock
	test -x $(SLURM_VENV)/bin/python || $(PYTHON) -m venv $(SLURM_VENV)
	$(SLURM_VENV)/bin/pip install --quiet --disable-pip-version-check --no-compile -r requirements-slurm.lock
	touch $(SLURM_STAMP)

# gperftools' tcmalloc, installed where it can be (root with apt-get; envs/tcmalloc.sh): every
# `orbsfm` command starts itself again under it (orbsfm/cli/allocator.py), and the tests run under
# it: the same numbers, a training step in 0.93x the time (docs/BENCHMARKS.md, "tcmalloc under every
# command").
allocator:
	@PYTHONPATH=$(CURDIR) envs/tcmalloc.sh $(PYTHON)
# the tests' processes start under it (ORBSFM_ALLOCATOR=system: glibc's malloc)
PRELOAD = LD_PRELOAD="$$($(BIN)/python -m orbsfm.cli.allocator)"

$(STAMP): pyproject.toml requirements.lock
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --disable-pip-version-check --no-compile -r requirements.lock
	$(BIN)/pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation -e .
	touch $(STAMP)

# The synthetic default, end to end: renders the world, trains, adapts, evaluates,
# and builds Table I (results/table1.csv, .md, .provenance.json), printed at the end,
# with the top view of every Table I route beside the truth.
# The slowest trainings first (config/config.yaml's runs): the demo's critical path.
# With other runs in the config, name theirs, or none: make demo DEMO_FIRST=
DEMO_FIRST ?= models/attention/checkpoint_best.pt models/concat/checkpoint_best.pt

# One training seed (config/demo.yaml); `snakemake results/table1.csv` trains the default's three.
DEMO_CONFIG ?= config/demo.yaml

demo: $(STAMP) allocator
	$(BIN)/snakemake --cores $(CORES) demo $(if $(DEMO_FIRST),--prioritize $(DEMO_FIRST)) --configfile $(DEMO_CONFIG)
	@cat results/table1.md
	@echo; echo "Trajectory figures (top view, every method beside the truth):"
	@ls results/figures/trajectories/*/*.png | sed 's/^/  /'

# Everything: the three tables, the figures and the HTML report.
all: $(STAMP) allocator
	$(BIN)/snakemake --cores $(CORES)
	$(BIN)/snakemake --report results/report.html

# Three workers on the 2 cores, one test file each at a time, in the order tests/conftest.py
# gives: attention's learning run, the SLURM file (which mostly waits on the cluster's
# scheduling, so a third worker uses the core it leaves) and the workflow from the start, then
# the other two learning runs on the first two workers free, then the rest. The SLURM test
# starts a one-node cluster (tests/cluster/slurm_up.sh; root, apt-get) and runs the runner venv.
# --no-compile (above): pip byte-compiles the 10,000 files of the venv at install, about a
# minute of a fresh set-up; Python compiles what it imports, once, on first use, and keeps it
# in __pycache__ -- unless PYTHONDONTWRITEBYTECODE is set (as on the project's VMs), when every
# process compiles torch's and Snakemake's sources again: 3.4 s against 1.7 s an `import torch`,
# 6.1 s against 2.0 s a dry run of the tiny DAG (docs/BENCHMARKS.md, "The test suite").
# The two venvs install side by side, each pip on one core: 88 s against 127 s one after the
# other (docs/BENCHMARKS.md, "The test suite"); apt-get's tcmalloc beside them.
test:
	$(MAKE) --no-print-directory -j3 $(STAMP) $(SLURM_STAMP) allocator
	$(PRELOAD) $(BIN)/python -m pytest -q -n 3 --dist loadfile --no-loadscope-reorder

test-fast: $(STAMP) allocator
	$(PRELOAD) $(BIN)/python -m pytest -q -m "not workflow and not learning"

lint: $(STAMP)
	$(BIN)/snakemake --lint

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_prepare.py

clean:
	rm -rf data prepared orb models predictions metrics groundtruth logs results .snakemake
