# Two entry points (see README): `make reproduce` and `make test`.
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
# test processes (pytest-xdist): the suite is dominated by numba compiling the kernels, one
# core per process, so two processes use a 2-core machine fully (`make test JOBS=0`: in one
# process)
JOBS ?= 2

.PHONY: reproduce test bench install clean

$(STAMP): pyproject.toml
	@echo "sidt: creating $(VENV) and installing sidt and its dependencies (a minute or two, once)"
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test]'
	touch $(STAMP)

install: $(STAMP)

reproduce: $(STAMP)
	$(VENV)/bin/sidt reproduce --out results

test: $(STAMP)
	$(PY) -m pytest -q -n $(JOBS)

bench: $(STAMP)
	$(PY) benchmarks/run.py

clean:
	rm -rf $(VENV) results build *.egg-info
