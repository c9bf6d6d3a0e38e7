# StoryMotion: `make demo` runs the main job (set-up included); `make test` runs the tests.
# Every target sets up what it needs; nothing here needs root except the optional system
# packages installed by scripts/setup-system.sh (Redis, Blender, Chromium).

PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
SM     := $(BIN)/storymotion
STAMP  := $(VENV)/.installed

.PHONY: help setup system web db demo test test-all lint bench train eval llm up down containers clean

help:
	@echo "make demo      set up (with the web player's three.js), build the database, generate the example story into out/"
	@echo "make test      set up, build the database, run the test suite (not the slow tests)"
	@echo "make test-all  the test suite including slow tests (training, full benchmarks)"
	@echo "make lint      ruff on every Python file, mypy on every package, no issue numbers in comments"
	@echo "make bench     run every benchmark (prints JSON; record results in bench/RESULTS.md)"
	@echo "make train     train the matching-feature autoencoder and the blending transformer"
	@echo "make eval      the paper's evaluation protocols, report under out/eval"
	@echo "make llm       build the real LLM (llama-cpp-python server + SmolLM2-135M, 6-21 min) and run its slow test"
	@echo "make up/down   run / stop Redis and the four services as local processes"
	@echo "make containers  build the images, run the compose stack, check it (generate, blender down and back)"

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	# torch is pinned (the CPU build); an unpinned torch would pull a CUDA build of several GB
	$(BIN)/pip install -q torch==2.13.0
	$(BIN)/pip install -q -e ".[dev]"
	touch $(STAMP)

setup: $(STAMP)

system:
	bash scripts/setup-system.sh

# The web player's three.js (npm, into gateway/web/node_modules): `storymotion serve` then has its 3D view.
web:
	bash scripts/setup-web.sh --no-browser

db: setup
	$(SM) db build

demo: setup web db
	bash scripts/demo.sh

test: setup system db
	bash scripts/run-tests.sh -m "not slow"

test-all: setup system db
	bash scripts/run-tests.sh

lint: setup
	$(BIN)/ruff check .  # every tracked Python file (ruff follows .gitignore)
	$(BIN)/python scripts/check_comments.py  # no issue numbers in comments: history lives in commits
	$(BIN)/mypy proto motioncore motiondb runtime services gateway evaluation scripts storymotion bench  # every package

bench: setup db
	bash scripts/bench.sh

train: setup db
	bash scripts/train.sh

eval: setup db
	$(SM) eval all --report out/eval

# The scheduler's real LLM: llama-cpp-python's server in .cache/llm-venv (too slow to build for every make test).
llm: setup
	bash scripts/llm.sh install
	$(BIN)/pytest -q -m slow tests/scheduler/test_llm_real.py

up: setup db
	bash scripts/up.sh

down:
	bash scripts/down.sh

# The real containers end to end (scripts/containers.sh): build, compose up, generate, kill and
# restart the blender, compose down. As root it makes what a machine without registries lacks.
containers: setup db
	bash scripts/containers.sh

clean:
	rm -rf out .run .pytest_cache .mypy_cache .ruff_cache
