# pad-mini: the two commands (see README). Everything installs into .venv from environment.txt.
PY      := .venv/bin/python
STAMP   := .venv/.installed
NOTEBOOKS := $(sort $(wildcard notebooks/*.ipynb))

.PHONY: tutorial test lab bootstrap figures clean

bootstrap: $(STAMP)

$(STAMP): environment.txt pyproject.toml
	test -x $(PY) || python3 -m venv .venv
	$(PY) -m pip install --upgrade pip
	$(PY) -m pip install -r environment.txt
	$(PY) -m pip install --no-deps -e .
	touch $(STAMP)

# Execute every notebook in order, headless, into build/ (.ipynb with outputs + .html).
# One torch thread by default (TUTORIAL_THREADS=2 for two): with a core taken by other work, two
# threads wait on each other at every op (measured: ~9 s per cpu-preset update instead of ~0.4 s).
TUTORIAL_THREADS ?= 1
tutorial: $(STAMP)
	mkdir -p build
	@for nb in $(NOTEBOOKS); do \
	  echo "== $$nb"; \
	  OMP_NUM_THREADS=$(TUTORIAL_THREADS) $(PY) -m jupyter nbconvert --to notebook --execute --ExecutePreprocessor.timeout=-1 \
	    --output-dir build "$$nb" || exit 1; \
	  $(PY) -m jupyter nbconvert --to html --output-dir build "build/$$(basename $$nb)" || exit 1; \
	done

# Unit and pipeline tests, then every notebook in fast mode (pytest exits 5 when it collects nothing).
# The notebooks' kernels get one torch thread, as in `tutorial` (TEST_THREADS=2 for two): on a machine
# whose other core is busy, notebook 05's evaluation with two threads ran past nbmake's 1,200 s limit.
TEST_THREADS ?= 1
test: $(STAMP)
	PAD_MINI_FAST=1 $(PY) -m pytest tests/
	PAD_MINI_FAST=1 OMP_NUM_THREADS=$(TEST_THREADS) $(PY) -m pytest --nbmake --nbmake-timeout=1200 notebooks/; \
	  rc=$$?; [ $$rc -eq 0 ] || [ $$rc -eq 5 ]

# JupyterLab refuses to start as root (a container, a cloud machine) unless told it may.
ROOT_FLAG := $(if $(filter 0,$(shell id -u)),--allow-root,)
lab: $(STAMP)
	$(PY) -m jupyter lab $(ROOT_FLAG) notebooks/

# The README's figures (data/figures/*.png) from the shipped results and logs.
figures: $(STAMP)
	$(PY) -m pad_mini.figures

clean:
	rm -rf build
