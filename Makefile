# Two commands from a fresh machine: `make demo` and `make test`.
PYTHON ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: setup demo test lint bench clean

setup: $(STAMP)

$(STAMP): pyproject.toml constraints.txt scripts/system-deps.sh package.json package-lock.json src/skitter/report/viewer.js
	bash scripts/system-deps.sh
	@command -v $(PYTHON) >/dev/null 2>&1 || { echo "need $(PYTHON)"; exit 2; }
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade-strategy only-if-needed -c constraints.txt -e ".[test]"
	$(BIN)/python -m skitter.kernels
	@command -v npm >/dev/null 2>&1 || { echo "need node and npm (Node 20)"; exit 2; }
	npm ci --no-audit --no-fund --loglevel=error
	node_modules/.bin/esbuild src/skitter/report/viewer.js --bundle --format=iife --minify \
		--legal-comments=none --log-level=warning --outfile=build/viewer.bundle.js
	touch $(STAMP)

demo: setup
	$(BIN)/skitter run bridge --out out/bridge

lint: setup
	$(BIN)/ruff check src tests bench scripts
	$(BIN)/ruff format --check src tests bench scripts
	$(BIN)/mypy src

test: lint
	$(BIN)/python -m pytest -q

bench: setup
	taskset -c 0 $(BIN)/python bench/run.py

clean:
	rm -rf $(VENV) out bench/results.json node_modules build
