# ROBI — two commands: `make run` (set up + main job: the web GUI), `make test` (set up + whole
# suite). Set-up: a Python venv, the front end (npm ci + Vite build into src/robi/interfaces/web/static)
# and, for the browser tests, Debian's chromium.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.robi-installed
WEB    := src/robi/interfaces/web/static/index.html
NODE   := web/node_modules/.package-lock.json
SUDO   := $(shell [ "$$(id -u)" = 0 ] || echo sudo)
HOST   ?= 127.0.0.1
PORT   ?= 8000

.PHONY: setup warm run demo test check lint bench chromium clean dist docs

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[test]'
	touch $(STAMP)

$(NODE): web/package.json web/package-lock.json
	cd web && npm ci --no-audit --no-fund --loglevel=error

$(WEB): $(NODE) web/index.html web/vite.config.ts web/tsconfig.json $(wildcard web/src/*)
	cd web && npm run build --silent

setup: $(STAMP) $(WEB)

# Debian's chromium for the Playwright tests (never a downloaded browser)
chromium:
	@command -v chromium >/dev/null 2>&1 || { echo "installing Debian's chromium"; \
	  $(SUDO) apt-get update -qq && \
	  $(SUDO) env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null; }

# compile ROBI's numerical code for this machine now (once per version; quick when done)
warm: setup
	$(BIN)/robi warm

run: setup warm
	$(BIN)/robi serve --host $(HOST) --port $(PORT) --data-dir robi-data

demo: setup
	$(BIN)/robi demo --out out

# the whole suite, a process per core (pytest-xdist; a file's tests share one process and its
# fixtures); the 25 slowest tests are listed at the end
test: setup chromium lint warm docs
	$(BIN)/pytest -q -n auto --dist loadfile --durations=25

# while you work: lint and the tests not marked slow (browser, studies, subprocess runs)
check: setup
	$(BIN)/ruff check src tests benchmarks examples docs/conf.py
	$(BIN)/pytest -q -n auto --dist loadfile -m "not slow"

# the documentation site, strictly (a warning fails the build); the gallery's examples run
docs: setup
	$(BIN)/sphinx-build -W --keep-going -q -b html docs docs/_build/html
	@echo "docs: docs/_build/html/index.html"

lint: setup
	$(BIN)/ruff check src tests benchmarks examples docs/conf.py
	cd web && npx tsc --noEmit

bench: setup chromium
	$(BIN)/pip install --quiet -e '.[test,bench]'
	$(BIN)/python benchmarks/bench_simulate.py
	$(BIN)/python benchmarks/bench_whipple_linear.py
	$(BIN)/python benchmarks/bench_whipple_nonlinear.py
	$(BIN)/python benchmarks/bench_sweep.py
	$(BIN)/python benchmarks/bench_control.py
	$(BIN)/python benchmarks/bench_web.py
	$(BIN)/python benchmarks/bench_robustness.py
	$(BIN)/python benchmarks/bench_load.py
	$(BIN)/python benchmarks/bench_cli.py
	$(BIN)/python benchmarks/bench_turns.py
	$(BIN)/python benchmarks/bench_optimal.py

# the wheel and sdist, with the built front end inside (pip install them where there is no Node)
dist: setup
	rm -rf dist
	$(BIN)/python -m build --no-isolation --outdir dist
	$(BIN)/python -c "import sys, zipfile, glob; w = glob.glob('dist/*.whl')[0]; \
	  names = zipfile.ZipFile(w).namelist(); \
	  sys.exit(0 if 'robi/interfaces/web/static/index.html' in names else \
	           'the wheel has no front end: ' + w)"
	@ls -l dist

clean:
	rm -rf $(VENV) out dist build docs/_build docs/generated docs/auto_examples docs/guide/cli.md .pytest_cache .ruff_cache web/node_modules src/robi/interfaces/web/static
