# grainflow set-up and entry points. `make demo` and `make test` install whatever is missing
# (Debian packages, the .venv, the project) and are idempotent: a second run installs nothing.

SHELL := /bin/bash
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.grainflow-installed
# Debian's solvers, the Python packages compiled against Debian's numpy, and the headless browser
# the report tests look at pages with (same package name on Debian 12 and 13).
DEBIAN_PACKAGES := liggghts liggghts-doc python3-dolfinx python3-petsc4py python3-numba \
                   python3-scipy python3-matplotlib python3-venv python3-pip openmpi-bin \
                   chromium
PYTEST_ARGS ?= -m "not slow"

.PHONY: demo test install system-packages bench clean-venv

demo: install
	$(VENV)/bin/grainflow check
	$(PY) workflows/demo.py --out results/demo

test: install
	$(PY) -m pytest $(PYTEST_ARGS)

bench: install
	for b in bench/bench_*.py; do $(PY) $$b || exit 1; done

install: system-packages $(STAMP)

system-packages:
	@missing=""; for p in $(DEBIAN_PACKAGES); do \
	  dpkg-query -W -f='$${Status}' $$p 2>/dev/null | grep -q "install ok installed" || missing="$$missing $$p"; \
	done; \
	if [ -n "$$missing" ]; then \
	  echo "installing Debian packages:$$missing"; \
	  apt-get update -q && DEBIAN_FRONTEND=noninteractive apt-get install -y -q $$missing; \
	fi

# The venv sees Debian's dolfinx/petsc4py/numba; numpy is pinned to Debian's build so that pip
# never replaces the numpy they were compiled against.
$(STAMP): pyproject.toml
	test -x $(PY) || /usr/bin/python3 -m venv --system-site-packages $(VENV)
	/usr/bin/python3 -c "import numpy, scipy; print(f'numpy=={numpy.__version__}'); print(f'scipy=={scipy.__version__}')" > $(VENV)/constraints.txt
	$(PY) -m pip install -q --disable-pip-version-check -c $(VENV)/constraints.txt -e '.[test,cluster]'
	$(PY) -c "import numpy, dolfinx, petsc4py; print('venv ok: numpy', numpy.__version__, 'dolfinx', dolfinx.__version__)"
	touch $(STAMP)

clean-venv:
	rm -rf $(VENV)
