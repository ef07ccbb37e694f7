# flight-diagrams developer entry points.
#   make test     create .venv, install the project with its test extras, run the whole suite (one pytest
#                 worker per CPU: pytest-xdist)
#   make qualify  the same set-up, then the main job: fly and qualify both vehicles (see README)
#   make bench    the benchmarks in bench/
#   make browser  best effort: Debian's chromium for the browser tests (they skip without it; never fails)
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: test qualify bench browser venv clean

venv: $(STAMP)

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test,bench,browser,cluster]'
	touch $(STAMP)

# pytest exits 5 when it collected no test: that is a failure here, not a pass.
test: $(STAMP)
	@$(PY) -m pytest -q -n auto; rc=$$?; \
	if [ $$rc -eq 5 ]; then echo "make test: pytest collected no tests" >&2; exit 1; fi; \
	exit $$rc

qualify: $(STAMP)
	$(VENV)/bin/flight-diagrams doctor
	$(VENV)/bin/flight-diagrams qualify all

bench: $(STAMP)
	for b in bench/[a-z]*.py; do echo "== $$b"; $(PY) $$b || exit 1; done

# Needs root and apt (Debian); anything else prints why and carries on.
browser:
	@if command -v chromium >/dev/null 2>&1 || [ -x /usr/bin/chromium ]; then \
		echo "make browser: chromium is installed"; \
	elif command -v apt-get >/dev/null 2>&1; then \
		{ timeout 900 apt-get update -qq && DEBIAN_FRONTEND=noninteractive timeout 900 apt-get install -y -qq chromium; } \
			>/dev/null 2>&1 && echo "make browser: installed chromium" \
			|| echo "make browser: could not install chromium; the browser tests will be skipped" >&2; \
	else \
		echo "make browser: no apt-get; the browser tests will be skipped without chromium" >&2; \
	fi

clean:
	rm -rf $(VENV) artifacts .pytest_cache .hypothesis
