# flight-diagrams developer entry points.
#   make test     create .venv, install the project with its test extras, run the whole suite
#   make qualify  the same set-up, then the main job: fly and qualify both vehicles (see README)
#   make bench    the benchmarks in bench/
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: test qualify bench venv clean

venv: $(STAMP)

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test,bench]'
	touch $(STAMP)

# pytest exits 5 when it collected no test: that is a failure here, not a pass.
test: $(STAMP)
	@$(PY) -m pytest -q; rc=$$?; \
	if [ $$rc -eq 5 ]; then echo "make test: pytest collected no tests" >&2; exit 1; fi; \
	exit $$rc

qualify: $(STAMP)
	$(VENV)/bin/flight-diagrams doctor
	$(VENV)/bin/flight-diagrams qualify all

bench: $(STAMP)
	for b in bench/[a-z]*.py; do echo "== $$b"; $(PY) $$b || exit 1; done

clean:
	rm -rf $(VENV) artifacts .pytest_cache .hypothesis
