# Two commands matter: `make demo` and `make test`. Both set everything up first.
PYTHON ?= python3.11
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
# pytest-xdist workers of make test and make test-fast (auto: one per core)
TEST_WORKERS ?= auto

.PHONY: setup demo test test-fast test-wheel lint schemas experiment fidelity compare clean

setup: $(STAMP)

$(STAMP): pyproject.toml Makefile
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	# torch first, pinned, so the CPU wheel on this disk is used (never a CUDA build)
	$(BIN)/python -m pip install --quiet torch==2.13.0
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

demo: setup
	$(BIN)/lfhcp-data generate synthetic --run runs/default

# Everything: lint and types, unit and integration tests, the interop checks with real clients,
# and the wheel installed on its own.
test: setup lint
	$(BIN)/python -m pytest -n $(TEST_WORKERS) --dist loadfile
	bash .ci/check-wheel

# Unit tests only: no whole pipeline, no Dask cluster, no S3 server, no cvxpy oracle, no training.
test-fast: setup
	$(BIN)/python -m pytest -n $(TEST_WORKERS) --dist loadfile -m "not integration and not interop"

test-wheel: setup
	bash .ci/check-wheel

lint: setup
	$(BIN)/ruff check lfhcp_data tests benchmarks experiments
	$(BIN)/ruff format --check lfhcp_data tests benchmarks experiments
	$(BIN)/mypy

schemas: setup
	$(BIN)/lfhcp-data schemas lfhcp_data/schemas

# An experiment spec (hours on 2 cores; default issue 17's diversity question, SPEC=experiments/levers.toml
# for issue 26's levers): each variant's dataset from RECORDING, planners over 3 training seeds, all
# evaluated with the baselines, one table in runs/<spec name>/results/table.md. EXPERIMENT_SET passes
# --set overrides to every variant (e.g. a shorter h_psi schedule), VARIANTS="a b" runs a subset.
RECORDING ?= ../shared/data/jackal-odometry-1ms.p
SPEC ?= experiments/diversity.toml
experiment: setup
	$(BIN)/lfhcp-data experiment $(SPEC) --recording $(RECORDING) --out runs/$(basename $(notdir $(SPEC))) \
		$(foreach v,$(VARIANTS),--variant $(v)) $(EXPERIMENT_SET)

# Issue 15's fidelity table (hours on 2 cores): the paper, public and diverse pipelines over h_psi
# seeds 0, 1 and 2 (SEEDS=...), the table in runs/fidelity/table.md. FIDELITY_SET passes --set
# overrides to every generate.
fidelity: setup
	LFHCP_DATA=$(BIN)/lfhcp-data PYTHON=$(BIN)/python bash experiments/fidelity.sh $(RECORDING) runs/fidelity $(FIDELITY_SET)

# Issue 25's comparison (many hours on 2 cores): the paper and dyna-lflh pipelines on RECORDING (h_psi
# seeds SEEDS, default 0; SEEDS="0 1 2" for three), planner-cpu planners with training seeds 0, 1, 2 on
# each, one evaluate of them all with the baselines, the tables in runs/compare/table.md. COMPARE_SET
# passes --set overrides to both pipelines' generate.
compare: setup
	SEEDS="$(or $(SEEDS),0)" LFHCP_DATA=$(BIN)/lfhcp-data PYTHON=$(BIN)/python bash experiments/compare.sh $(RECORDING) runs/compare $(COMPARE_SET)

clean:
	rm -rf $(VENV) runs
