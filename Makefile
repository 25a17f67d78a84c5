# optgait: two commands do all set-up.  `make demo` and `make test` create .venv when it is missing.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: demo test test-talos test-browser lint bench figures lab clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/optgait solve problems/seed001_human_like.toml --out out/seed001_human_like --force

# pytest-xdist spreads the tests over one process per core (-n auto); loadgroup keeps the tests
# of a module's own solve (or notebook run) on one of them (tests/conftest.py).
test: $(STAMP)
	$(BIN)/ruff check optgait tests benchmarks docs
	$(BIN)/mypy
	$(BIN)/python -m pytest -q -n auto --dist loadgroup

# Talos (example-robot-data: a 131 MB download, 414 MB installed) is an optional extra, installed here only.
test-talos: $(STAMP)
	$(BIN)/python -m pip install --quiet -e '.[dev,talos]'
	$(BIN)/python -m pytest -q -m talos tests/test_models.py

# The 3-D replay rendered in headless Chromium (Debian's package, installed with apt-get when
# missing: root and the system package manager, so not part of `make test`).
test-browser: $(STAMP)
	command -v chromium >/dev/null 2>&1 || (apt-get update && apt-get install -y chromium)
	$(BIN)/python -m optgait.cli solve problems/seed002_biped14_walk.toml --out out/browser/seed002 \
	    --force --animate --no-figures --quiet
	$(BIN)/python tests/browser/check_animation.py out/browser/seed002/animation.html \
	    --shots out/browser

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
	$(BIN)/python benchmarks/end_to_end.py
	if test -f benchmarks/scaling.py; then $(BIN)/python benchmarks/scaling.py; fi
	$(BIN)/python benchmarks/correction.py --repeats 3 --fine --out benchmarks/results/correction.json
	$(BIN)/python benchmarks/free_steps.py --out benchmarks/results/free_steps.json
	$(BIN)/python benchmarks/heel_toe.py
	$(BIN)/python benchmarks/report.py

# The README's images (docs/images/*.png) from real solves and a sweep (about a minute).
figures: $(STAMP)
	$(BIN)/python docs/make_figures.py

# JupyterLab (the `lab` extra, from PyPI) installed only when missing, then notebooks/ in it.
# LAB_ARGS passes options, e.g. make lab LAB_ARGS='--no-browser --port 8890'.
LAB_ARGS ?=
lab: $(STAMP)
	$(BIN)/python -c 'import jupyterlab' 2>/dev/null || $(BIN)/python -m pip install --quiet -e '.[dev,lab]'
	$(BIN)/jupyter lab --notebook-dir=notebooks $(LAB_ARGS)

clean:
	rm -rf out .pytest_cache .mypy_cache .ruff_cache
