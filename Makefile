# The README's two commands: `make run` (main job, default scene) and `make test`.
# Both create .venv and install the project into it when missing.
PYTHON ?= python3.12
VENV ?= .venv
OUT ?= results/default
PY := $(VENV)/bin/python

.PHONY: run test test-long bench clean-venv

$(VENV)/.installed: pyproject.toml scripts/bootstrap.sh
	bash scripts/bootstrap.sh "$(PYTHON)" "$(VENV)"

run: $(VENV)/.installed
	$(PY) -m micro.melt_report --out $(OUT)
	$(VENV)/bin/cfpeek run default --out $(OUT)

# The tests that launch mpiexec (mark `mpi`, set in tests/conftest.py) run after the
# others, alone: two ranks that share a core with a third process wait on each other.
# The others run on TEST_WORKERS pytest-xdist workers, one BLAS thread each. The
# ladders and slow paths (mark `long`) are `make test-long`; .ci/run runs both.
TEST_WORKERS ?= auto
test: $(VENV)/.installed
	@OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1 \
	  $(PY) -m pytest -q -n $(TEST_WORKERS) --dist worksteal -m "not mpi and not long"; a=$$?; \
	  $(PY) -m pytest -q -m "mpi and not long"; b=$$?; \
	  echo "make test: the serial-rank tests exited $$a, the mpiexec tests $$b"; \
	  exit $$(( a != 0 ? a : b ))

test-long: $(VENV)/.installed
	$(PY) -m pytest -q -m long

bench: $(VENV)/.installed
	$(PY) bench/melt_single_element.py

clean-venv:
	rm -rf $(VENV)
