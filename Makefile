# Two entry points (see README.md): `make run` runs the main job, `make test` runs the tests.
# Each installs what it needs: system libraries for offscreen OpenGL (apt-get, when missing),
# a virtual environment in .venv, and the package with its development extras.
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.firebench-installed
OUT ?= out
SCENARIO ?= paper_field_test
SYSTEM_PACKAGES := libegl1 libgl1 libgl1-mesa-dri libosmesa6

.PHONY: run demo test bench install system-deps

# The main job: the default scenario (the paper's field experiment) end to end; writes
# $(OUT)/$(SCENARIO)/metrics.json and report.html; fails when its expected bounds are not met.
run: $(STAMP)
	MUJOCO_GL=$${MUJOCO_GL:-egl} $(VENV)/bin/firebench run $(SCENARIO) --out $(OUT)/$(SCENARIO)

demo: $(STAMP)
	$(VENV)/bin/firebench demo --out $(OUT)/demo

test: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .
	$(PY) -m pytest

bench: $(STAMP)
	$(VENV)/bin/firebench bench fusion --json $(OUT)/bench_fusion.json

install: $(STAMP)

system-deps:
	@missing=""; for p in $(SYSTEM_PACKAGES); do \
	  dpkg-query -W -f='$${Status}' $$p 2>/dev/null | grep -q "install ok installed" || missing="$$missing $$p"; \
	done; \
	if [ -n "$$missing" ]; then \
	  echo "installing system packages:$$missing"; \
	  if [ "$$(id -u)" = 0 ]; then SUDO=""; else SUDO="sudo"; fi; \
	  $$SUDO apt-get update -q && DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -q $$missing; \
	fi

$(STAMP): pyproject.toml
	$(MAKE) system-deps
	python3 -c 'import sys; sys.exit(0 if sys.version_info >= (3, 11) else "firebench needs Python >= 3.11")'
	python3 -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[dev]'
	touch $(STAMP)
