# optgait: two commands do all set-up.  `make demo` and `make test` create .venv when it is missing.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: demo test test-talos lint bench clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/optgait solve problems/seed001_human_like.toml --out out/seed001_human_like --force

test: $(STAMP)
	$(BIN)/ruff check optgait tests benchmarks
	$(BIN)/mypy
	$(BIN)/python -m pytest -q

# Talos (example-robot-data: a 131 MB download, 414 MB installed) is an optional extra, installed here only.
test-talos: $(STAMP)
	$(BIN)/python -m pip install --quiet -e '.[dev,talos]'
	$(BIN)/python -m pytest -q -m talos tests/test_models.py

# Every benchmark at full size (minutes; run it on a quiet machine), then the README's marked
# blocks from the results.  The bench extra brings pydrake for Drake's ZmpPlanner row.
bench: $(STAMP)
	$(BIN)/python -m pip install --quiet -e '.[dev,bench]'
	$(BIN)/python benchmarks/nlp_scaling.py
	$(BIN)/python benchmarks/patterns.py
	$(BIN)/python benchmarks/verify.py --out benchmarks/results/verify.json
	$(BIN)/python benchmarks/figures.py --out benchmarks/results/figures.json
	$(BIN)/python benchmarks/sweep.py
	$(BIN)/python benchmarks/compare_planners.py
	if test -f benchmarks/scaling.py; then $(BIN)/python benchmarks/scaling.py; fi
	$(BIN)/python benchmarks/report.py

clean:
	rm -rf out .pytest_cache .mypy_cache .ruff_cache
