# The whole set-up on a fresh machine that has Python >= 3.11 and make.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin

.PHONY: demo test lint bench studies clean

$(BIN)/activate:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(VENV)/.installed: pyproject.toml | $(BIN)/activate
	$(BIN)/python -m pip install --quiet -e .
	touch $@

$(VENV)/.installed-dev: pyproject.toml | $(BIN)/activate
	$(BIN)/python -m pip install --quiet -e ".[dev]"
	touch $@ $(VENV)/.installed

demo: $(VENV)/.installed
	$(BIN)/mcvesicle reproduce --quick --out results

test: $(VENV)/.installed-dev
	$(BIN)/ruff check src tests benchmarks
	$(BIN)/mypy src
	$(BIN)/python -m pytest -q -n auto --maxprocesses 4

lint: $(VENV)/.installed-dev
	$(BIN)/ruff check src tests benchmarks
	$(BIN)/mypy src

bench: $(VENV)/.installed
	$(BIN)/mcvesicle bench

# The tables of docs/studies.md, one file each under results/studies/ (make -j2 studies
# runs two at a time; each table's command and time are on the page).
STUDIES := pressure_probe probe_engines fig6_m4 tumbling_thresholds trembling_map \
           inference_grid inference_pressure
STUDY_ARGS_tumbling_thresholds := --confirm
STUDY_ARGS_pressure_probe := --figure results/studies/pressure_probe.png
studies: $(STUDIES:%=results/studies/%.md)

results/studies/%.md: benchmarks/%.py | $(VENV)/.installed
	mkdir -p results/studies
	$(BIN)/python $< $(STUDY_ARGS_$*) > $@.part && mv $@.part $@

clean:
	rm -rf $(VENV) results .pytest_cache
