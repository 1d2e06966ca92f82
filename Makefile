# The README's two commands: `make run` (main job, default scene) and `make test`.
# Both create .venv and install the project into it when missing.
PYTHON ?= python3.12
VENV ?= .venv
OUT ?= results/default
PY := $(VENV)/bin/python

.PHONY: run test bench clean-venv

$(VENV)/.installed: pyproject.toml scripts/bootstrap.sh
	bash scripts/bootstrap.sh "$(PYTHON)" "$(VENV)"

run: $(VENV)/.installed
	$(PY) -m micro.melt_report --out $(OUT)
	$(VENV)/bin/cfpeek run default --out $(OUT)

test: $(VENV)/.installed
	$(PY) -m pytest -q

bench: $(VENV)/.installed
	$(PY) bench/melt_single_element.py

clean-venv:
	rm -rf $(VENV)
