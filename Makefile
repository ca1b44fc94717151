# Two commands from a fresh machine: `make demo` and `make test`.
PYTHON ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

# The Blender test's venv: bpy 5.2 is Blender as a Python module and needs Python 3.13
# exactly: the first python3.13 that runs (PATH, then pyenv's).
BLENDER_VENV := .venv-blender
BLENDER_STAMP := $(BLENDER_VENV)/.installed
PYTHON313 ?= $(shell for p in python3.13 $(wildcard $(HOME)/.pyenv/versions/3.13*/bin/python3.13) \
	/usr/local/bin/python3.13 /usr/bin/python3.13; do $$p -c '' >/dev/null 2>&1 && { echo $$p; break; }; done)

.PHONY: setup kernels blender demo test lint bench soak clean

setup: $(STAMP)

$(STAMP): pyproject.toml constraints.txt scripts/system-deps.sh package.json package-lock.json src/skitter/report/viewer.js
	bash scripts/system-deps.sh
	@command -v $(PYTHON) >/dev/null 2>&1 || { echo "need $(PYTHON)"; exit 2; }
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade-strategy only-if-needed -c constraints.txt -e ".[test]"
	$(BIN)/python -m skitter.kernels
	# skitter's own bytecode, once: where PYTHONDONTWRITEBYTECODE is set, every run would
	# compile its source again (half a second of each run's start-up).
	$(BIN)/python -m compileall -q src/skitter
	@command -v npm >/dev/null 2>&1 || { echo "need node and npm (Node 20)"; exit 2; }
	npm ci --no-audit --no-fund --loglevel=error
	node_modules/.bin/esbuild src/skitter/report/viewer.js --bundle --format=iife --minify \
		--legal-comments=none --log-level=warning --outfile=build/viewer.bundle.js
	touch $(STAMP)

# The kernels built ahead of time follow the kernel sources (kernels/aot.py): after an edit
# there this builds them again (a minute and a half); otherwise it only checks (a second).
kernels: $(STAMP)
	$(BIN)/python -m skitter.kernels

blender: $(BLENDER_STAMP)

$(BLENDER_STAMP): tests/blender/requirements.txt scripts/system-deps.sh
	bash scripts/system-deps.sh
	@test -n "$(PYTHON313)" || { echo "need python3.13 for bpy (the Blender test)"; exit 2; }
	$(PYTHON313) -m venv $(BLENDER_VENV)
	$(BLENDER_VENV)/bin/pip install --quiet -r tests/blender/requirements.txt
	touch $(BLENDER_STAMP)

demo: kernels
	$(BIN)/skitter run bridge --out out/bridge

lint: kernels
	$(BIN)/ruff check src tests bench scripts
	$(BIN)/ruff format --check src tests bench scripts
	$(BIN)/mypy src

test: lint $(BLENDER_STAMP)
	$(BIN)/python -m pytest -q -n 2 --dist loadfile

bench: kernels
	taskset -c 0 $(BIN)/python bench/run.py

# The long robustness checks (README "Robustness"): 600 simulated seconds of walking, and
# push survival against impulse (100 pushes at each of five impulses, on 2 workers).
soak: kernels
	$(BIN)/python scripts/soak.py --seconds 600 --out out/soak
	$(BIN)/python scripts/push_survival.py --runs 100 --workers 2 --out out/push_survival

clean:
	rm -rf $(VENV) $(BLENDER_VENV) out bench/results.json node_modules build
