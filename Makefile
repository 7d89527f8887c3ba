# Two commands on a fresh machine (Python 3.11 and make): `make run` and `make test`.
# The first use creates .venv from constraints.txt (torch pinned to its CPU build).

VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: run test

run: $(STAMP)
	$(VENV)/bin/mgtui --sim

test: $(STAMP)
	$(PY) -m pytest

$(STAMP): pyproject.toml constraints.txt
	python3 -m venv $(VENV)
	$(VENV)/bin/pip install -c constraints.txt -e '.[dev]'
	touch $(STAMP)
