# pbi — two commands: `make demo` and `make test` (`make test-fast` leaves out the tests that step
# MuJoCo physics or render). Each runs `make setup` first.
SHELL := /bin/bash
VENV  := .venv
PY    := $(VENV)/bin/python
PBI   := $(VENV)/bin/pbi
export MUJOCO_GL ?= egl
export PYOPENGL_PLATFORM ?= egl

# Debian packages needed for headless rendering (EGL on Mesa's llvmpipe) and video encoding.
DEB_PACKAGES := libegl1 libegl-mesa0 libgl1-mesa-dri libgl1 libglib2.0-0

.PHONY: setup setup-komo demo test test-fast lint bench clean system-packages

setup: system-packages $(VENV)/.installed

system-packages:
	@missing=""; for p in $(DEB_PACKAGES); do \
	  dpkg-query -W -f='$${Status}' $$p 2>/dev/null | grep -q "install ok installed" || missing="$$missing $$p"; \
	done; \
	if [ -n "$$missing" ]; then \
	  echo "installing Debian packages:$$missing"; \
	  SUDO=""; [ "$$(id -u)" -ne 0 ] && SUDO=sudo; \
	  $$SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -qq $$missing; \
	fi

$(VENV)/.installed: pyproject.toml
	@test -x $(PY) || python3 -m venv $(VENV) || { apt-get update -qq && \
	  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq python3-venv && python3 -m venv $(VENV); }
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e ".[dev]"
	@touch $@

# The optional KOMO peer of `pbi bench aico --peer komo`: the `robotic` package (rai) and the
# LAPACK it links against. Nothing else in pbi needs either.
KOMO_DEB_PACKAGES := liblapack3

setup-komo: setup
	@$(MAKE) --no-print-directory system-packages DEB_PACKAGES="$(KOMO_DEB_PACKAGES)"
	$(PY) -m pip install -q -e ".[komo]"

demo: setup
	$(PBI) demo --out runs/demo

test: setup
	$(PY) -m ruff check pbi tests
	$(PY) -m pytest -q

# lint and every test not marked physics or render (pytest markers, pyproject.toml)
test-fast: setup
	$(PY) -m ruff check pbi tests
	$(PY) -m pytest -q -m "not physics and not render"

bench: setup
	$(PBI) bench world --json

clean:
	rm -rf runs build *.egg-info
