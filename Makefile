# Set-up and main jobs. `make demo` and `make test` work on a fresh machine with Python 3 + pip.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
OUT    ?= out
# Small dense matrices only (LQR, trims): BLAS threads cost more than they save, and under
# load a multithreaded OpenBLAS made one gain-schedule build take 90 s instead of 1.6 s.
export OPENBLAS_NUM_THREADS ?= 1
export OMP_NUM_THREADS ?= 1

.PHONY: venv demo test test-fast bench lint clean

venv: $(STAMP)

$(STAMP): setup.py setup.cfg package.xml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[ros,test]'
	touch $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/quad-emergency demo --out $(OUT)/demo

test: $(STAMP)
	$(PY) -m flake8 quad_emergency test setup.py
	$(PY) -m pytest -q

test-fast: $(STAMP)
	$(PY) -m pytest -q -m "not slow and not ros"

bench: $(STAMP)
	$(VENV)/bin/quad-emergency bench --out docs/benchmarks.md

lint: $(STAMP)
	$(PY) -m flake8 quad_emergency test setup.py

clean:
	rm -rf $(OUT) build install log *.egg-info
