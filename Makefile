# Two commands for a fresh machine: `make demo` (the main job) and `make test`.
# Each creates or refreshes the virtualenv first; nothing else needs installing by hand.
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-$(shell sha1sum pyproject.toml | cut -c1-12)

.PHONY: demo test test-slow bench venv clean

$(STAMP): pyproject.toml
	test -x $(PY) || python3 -m venv $(VENV)
	$(PY) -m pip install -q -e '.[dev]'
	rm -f $(VENV)/.installed-* && touch $@

venv: $(STAMP)

# The main job: the smoke suite end to end (datasets, 16 cells, report, merged recording).
demo: $(STAMP)
	$(VENV)/bin/harness run suites/smoke.yaml
	$(VENV)/bin/harness report runs/smoke
	$(VENV)/bin/harness view runs/smoke --save runs/smoke/smoke.rrd
	@echo "report:    runs/smoke/report/index.html (and report.md)"
	@echo "recording: runs/smoke/smoke.rrd  (open with: $(VENV)/bin/rerun runs/smoke/smoke.rrd)"

test: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .
	$(VENV)/bin/mypy
	$(VENV)/bin/pytest -q -n 2

test-slow: $(STAMP)
	$(PY) -m pip install -q -e '.[dev,ray]'
	$(VENV)/bin/pytest -q -m slow

bench: $(STAMP)
	$(PY) -m pip install -q -e '.[dev,bench]'
	$(VENV)/bin/pytest -q -s -m benchmark tests/benchmarks --benchmark-columns=median,iqr,rounds

clean:
	rm -rf $(VENV)
