# Two entry points for a fresh machine: `make run` and `make test` (see README); `make docs` serves
# the documentation site.
VENV ?= .venv
BIN := $(VENV)/bin
SUDO := $(shell [ "$$(id -u)" = 0 ] || echo sudo)
# The suite's workers, one test module each at a time (the browser modules as one, one
# Chromium at a time). One by default: with three (TEST_WORKERS=3 make test) it takes 11 to 13
# minutes instead of 20, but some tests still measure the machine when two cores carry three
# modules at once (docs/tests.md, "Running part of it").
TEST_WORKERS ?= 1

.PHONY: setup run test bench browser lint docs

setup: $(VENV)/.installed web/node_modules/.installed

$(VENV)/.installed: pyproject.toml
	python3 -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -e '.[test,paper,tuning,client,docs]'
	# MAVProxy (a real router in the ArduSub tests), headless: its declared dependencies include
	# VTK and OpenCV (over 600 MB) for GUI modules a headless router never loads
	$(BIN)/pip install -q --no-deps 'MAVProxy==1.8.75'
	$(BIN)/pip install -q pillow pynmeagps defusedxml
	touch $@

web/node_modules/.installed: web/package.json web/package-lock.json
	cd web && npm ci --no-audit --no-fund
	touch $@

# Debian's Chromium for the browser tests (Playwright drives it; it downloads no browser).
browser:
	@command -v chromium >/dev/null 2>&1 || { $(SUDO) apt-get update -q && $(SUDO) apt-get install -y -q chromium; }

run: setup
	$(BIN)/gcs run

test: setup browser
	cd web && npm test --silent && npm run --silent typecheck
	$(BIN)/lint-imports --no-cache
	$(BIN)/mypy
	# the documentation site: a broken link or a docstring the reference cannot render fails the run
	d=$$(mktemp -d); NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict -d $$d; rc=$$?; rm -rf $$d; exit $$rc
	$(BIN)/pytest -q -n $(TEST_WORKERS) --dist loadgroup; rc=$$?; if [ $$rc -eq 5 ]; then echo "no tests collected"; exit 0; fi; exit $$rc

bench: setup
	$(BIN)/gcs bench sim
	$(BIN)/gcs bench loop
	$(BIN)/gcs bench recording
	$(BIN)/gcs bench tune

lint: setup
	$(BIN)/ruff check .

# The documentation site (mkdocs.yml, docs/), rebuilt on every change: http://127.0.0.1:8001
docs: setup
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs serve -a 127.0.0.1:8001
