# Two commands for a fresh machine: `make demo` (the main job) and `make test`.
# Each creates or refreshes the virtualenv first; nothing else needs installing by hand.
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-$(shell sha1sum pyproject.toml | cut -c1-12)

.PHONY: demo test test-slow bench venv clean

$(STAMP): pyproject.toml
	test -x $(PY) || python3 -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[dev]'
	rm -f $(VENV)/.installed-* && touch $@

venv: $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/harness demos make lift-mh --demos 12 --seed 0 --out runs/demo/lift-mh.hdf5
	$(VENV)/bin/harness demos info runs/demo/lift-mh.hdf5

test: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/pytest -q

test-slow: $(STAMP)
	$(VENV)/bin/pytest -q -m slow

bench: $(STAMP)
	$(PY) -m pip install -q -e '.[dev,bench]'
	$(VENV)/bin/pytest -q -m benchmark tests/benchmarks --benchmark-columns=median,iqr,rounds

clean:
	rm -rf $(VENV)
