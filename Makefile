# pad-mini: the two commands (README). Everything installs into .venv from environment.txt.
PY        := .venv/bin/python
STAMP     := .venv/.installed
NOTEBOOKS := $(sort $(wildcard notebooks/*.ipynb))
LECTURE   := notebooks/07_a_pad_in_one_sitting.ipynb
TUTORIAL  := $(filter-out $(LECTURE),$(NOTEBOOKS))

.PHONY: tutorial lecture test lab bootstrap figures reproduce ablations clean

bootstrap: $(STAMP)

$(STAMP): environment.txt pyproject.toml
	test -x $(PY) || python3 -m venv .venv
	$(PY) -m pip install --upgrade pip
	$(PY) -m pip install -r environment.txt
	$(PY) -m pip install --no-deps -e .
	touch $(STAMP)

# Execute notebooks 00-06 in order, headless, into build/ (.ipynb with outputs + .html); `make lecture`
# runs 07, which trains a model from scratch (about 1.5 h on two cores).
# pad_mini sets one torch thread per process where it plans or trains; evaluations use two worker processes.
tutorial lecture: $(STAMP)
	mkdir -p build
	@for nb in $(if $(filter lecture,$@),$(LECTURE),$(TUTORIAL)); do \
	  echo "== $$nb"; start=$$(date +%s); \
	  $(PY) -m jupyter nbconvert --to notebook --execute --ExecutePreprocessor.timeout=-1 \
	    --output-dir build "$$nb" || exit 1; \
	  $(PY) -m jupyter nbconvert --to html --output-dir build "build/$$(basename $$nb)" || exit 1; \
	  echo "== $$nb: $$(( $$(date +%s) - start )) s"; \
	done

# Unit and pipeline tests, then every notebook in fast mode (pytest exits 5 when it collects nothing).
test: $(STAMP)
	PAD_MINI_FAST=1 $(PY) -m pytest tests/
	PAD_MINI_FAST=1 $(PY) -m pytest --nbmake --nbmake-timeout=1200 notebooks/; \
	  rc=$$?; [ $$rc -eq 0 ] || [ $$rc -eq 5 ]

# JupyterLab refuses to start as root (a container, a cloud machine) unless told it may.
ROOT_FLAG := $(if $(filter 0,$(shell id -u)),--allow-root,)
lab: $(STAMP)
	$(PY) -m jupyter lab $(ROOT_FLAG) notebooks/

# The README's figures (data/figures/*.png) from the shipped checkpoints, logs and results.
figures: $(STAMP)
	$(PY) -m pad_mini.figures

# One shipped model from scratch: dataset (if missing), the recipe preset, g, the protocol, the curve.
# Resumable: run it again after an interruption. Two side by side: add THREADS=1 to each.
# PRESET=lecture-play trains the lecture preset instead; CURVE=N reads success every N updates.
DATASET ?= play
SEED    ?= 0
EVAL_SEED ?= 0
reproduce: $(STAMP)
	$(PY) -m pad_mini.reproduce --dataset $(DATASET) --seed $(SEED) --eval-seed $(EVAL_SEED) \
	  $(if $(THREADS),--threads $(THREADS) --workers $(THREADS),) $(if $(PRESET),--preset $(PRESET),) $(if $(CURVE),--curve $(CURVE),)

# The paper's evaluation-only ablations on a shipped model (5 tasks x 20 episodes on eval seed 0
# each): the replanning interval N (Fig. 6) and top-K. N = 1, K = 5 is the shipped read itself.
ABLATE := data/checkpoints/pad_cpu_cube-single-$(DATASET).pt
ablations: $(STAMP)
	for n in 2 4 8; do $(PY) -m pad_mini.evaluate --checkpoint $(ABLATE) --seed 0 --replan-every $$n \
	  --out data/results/$(DATASET)-evalseed0-N$$n.json || exit 1; done
	for k in 1 20; do $(PY) -m pad_mini.evaluate --checkpoint $(ABLATE) --seed 0 --top-k $$k \
	  --out data/results/$(DATASET)-evalseed0-K$$k.json || exit 1; done

clean:
	rm -rf build
