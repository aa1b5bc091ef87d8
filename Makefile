# Everything a fresh machine needs: `make train` (the main job) and `make test`.
# The editable install puts the checkout on sys.path, so Hydra finds hydra_plugins/ in place.
VENV ?= .venv
PY := $(VENV)/bin/python
export OMP_NUM_THREADS ?= 2

.PHONY: setup train test test-slow test-all

setup: $(VENV)/.installed

$(VENV)/.installed: pyproject.toml
	python3 -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e ".[test]"
	touch $@

train: setup
	$(VENV)/bin/cowvla train +ablation=motion_cot

test: setup
	$(PY) -m pytest -q

test-slow: setup
	$(PY) -m pytest -q -m slow

test-all: setup
	$(PY) -m pytest -q -m "slow or not slow"
