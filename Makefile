# Two commands do everything on a fresh machine (see README.md):
#   make demo   -- create .venv if missing, then run the main job on a bundled sample bag
#   make test   -- create .venv if missing, then lint and run the whole test suite
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.requirements-installed
PYTEST_ARGS ?=

.PHONY: venv test lint demo bench bags clean

$(STAMP): requirements.txt
	@test -x $(PY) || python3 -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check -r requirements.txt
	@touch $(STAMP)

venv: $(STAMP)

lint: venv
	$(PY) -m ruff check .

test: lint
	$(PY) -m pytest $(PYTEST_ARGS)

demo: venv
	$(PY) -m subsea_imu_ros.demo

bags: venv
	$(PY) bags/make_bags.py

bench: venv
	$(PY) benchmarks/run_all.py

clean:
	rm -rf build install log .pytest_cache
