# pbi — two commands: `make demo` and `make test` (`make test-fast` leaves out the tests that step
# MuJoCo physics or render). Each runs `make setup` first; the two tests also `make setup-komo`.
SHELL := /bin/bash
VENV  := .venv
PY    := $(VENV)/bin/python
PBI   := $(VENV)/bin/pbi
export MUJOCO_GL ?= egl
export PYOPENGL_PLATFORM ?= egl

# Debian packages needed for headless rendering (EGL on Mesa's llvmpipe) and video encoding.
DEB_PACKAGES := libegl1 libegl-mesa0 libgl1-mesa-dri libgl1 libglib2.0-0

.PHONY: setup setup-komo demo test test-fast lint bench clean system-packages browser

# The run report's browser side (web/package.json, pinned by web/package-lock.json): three.js,
# which `pbi report` inlines into report.html, and playwright-core for the browser test.
WEB := web

setup: system-packages $(VENV)/.installed $(WEB)/node_modules/.installed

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
	$(PY) -m pip install -q -e ".[dev,ray]"
	@touch $@

$(WEB)/node_modules/.installed: $(WEB)/package.json $(WEB)/package-lock.json
	@command -v npm >/dev/null || $(MAKE) --no-print-directory system-packages \
	  DEB_PACKAGES="nodejs npm"
	cd $(WEB) && npm ci --no-audit --no-fund --loglevel=error
	@touch $@

# Headless Chromium for the report's browser test (tests/test_report_browser.py), only for
# `make test`; nothing is done when it is installed already.
browser:
	@command -v chromium >/dev/null || $(MAKE) --no-print-directory system-packages \
	  DEB_PACKAGES="chromium"

# The optional KOMO peer of `pbi bench aico --peer komo`: the `robotic` package (rai) and the
# LAPACK it links against. Nothing else in pbi needs either; `make test` installs both so that
# the KOMO tests run instead of skipping (about 1.5 min once on a fresh machine: a 59 MB wheel).
KOMO_DEB_PACKAGES := liblapack3

setup-komo: setup $(VENV)/.komo-installed

$(VENV)/.komo-installed: pyproject.toml
	@$(MAKE) --no-print-directory system-packages DEB_PACKAGES="$(KOMO_DEB_PACKAGES)"
	$(PY) -m pip install -q -e ".[komo]"
	@touch $@

demo: setup
	$(PBI) demo --out runs/demo

test: setup-komo browser
	$(PY) -m ruff check pbi tests
	$(PY) -m mypy
	$(PY) -m pytest -q

# lint, type check and every test not marked physics or render (pytest markers, pyproject.toml)
test-fast: setup-komo
	$(PY) -m ruff check pbi tests
	$(PY) -m mypy
	$(PY) -m pytest -q -m "not physics and not render"

bench: setup
	$(PBI) bench world --json

clean:
	rm -rf runs build *.egg-info
