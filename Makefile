# xcav — two commands: `make run` (default scene) and `make test` (test suite).
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
SCENE  ?= scenes/default.toml
OUT    ?= results/default
JOBS   ?= 2

.PHONY: run paper test test-all bench setup clean

$(STAMP): pyproject.toml tools/make-venv.sh
	@bash tools/make-venv.sh

setup: $(STAMP)

run: $(STAMP)
	$(BIN)/xcav run $(SCENE) -o $(OUT)

# the paper's whole chain (beam -> MD hand-off -> channel, crater, scorecard) on $(JOBS) ranks
paper: $(STAMP)
	$(BIN)/mpirun -n $(JOBS) $(BIN)/xcav run scenes/paper.toml -o results/paper

# fast, meaningful subset (slow physics runs excluded); whole suite < 15 min on 2 cores
test: $(STAMP)
	$(BIN)/python -m pytest -m "not slow" -n $(JOBS) --durations=15

# everything, including the slow physics runs
test-all: $(STAMP)
	$(BIN)/python -m pytest -n $(JOBS) --durations=25

bench: $(STAMP)
	@for b in benchmarks/bench_*.py; do echo "== $$b"; $(BIN)/python $$b || exit 1; done

clean:
	rm -rf results .pytest_cache
