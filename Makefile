# make demo  — the main job: gtc reproduce, the paper's Sec. 4 in simulation, report in gtc-report/
# make test  — all tests: C++ (ctest) and Python (pytest)
# make bench — speed measurements (never part of the tests)
# make docs  — the documentation site in docs/_build/html (Sphinx, offline, warnings are errors)
# make mutation — mutation run of the verdict rules (cosmic-ray; slow, not part of make test)

PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
PIP := $(VENV)/bin/pip
DEPS_STAMP := $(VENV)/.deps-installed
BUILD_DIR := build/py
INSTALL_STAMP := $(BUILD_DIR)/.installed
SOURCES := $(shell find cpp src -type f \( -name '*.cpp' -o -name '*.hpp' -o -name '*.py' \)) CMakeLists.txt pyproject.toml

.PHONY: all install demo test test-cpp test-python bench docs mutation clean

all: install

$(PY):
	$(PYTHON) -m venv $(VENV)

# the heavy wheels (Pinocchio, Boost, Eigen ... about 800 MB) are installed once
$(DEPS_STAMP): requirements-dev.txt | $(PY)
	$(PIP) install --quiet -r requirements-dev.txt
	touch $@

# build without isolation against the wheels above; the build tree is kept,
# so a rebuild only recompiles what changed; the C++ tests are built with it
$(INSTALL_STAMP): $(DEPS_STAMP) $(SOURCES)
	$(PIP) install --quiet --no-build-isolation --no-deps \
	  -C build-dir=$(BUILD_DIR) -C cmake.define.GTC_BUILD_TESTS=ON -C cmake.define.GTC_BUILD_PYTHON=ON .
	touch $@

install: $(INSTALL_STAMP)

demo: install
	$(VENV)/bin/gtc reproduce --out gtc-report

test-cpp: install
	ctest --test-dir $(BUILD_DIR) --output-on-failure

test-python: install
	$(PY) -m pytest -q

test: test-cpp test-python

# paired ratios on both arms, Python and Dask rows, RESULTS.md, results.json and
# the "Measured cost" block of docs/performance.rst (benchmarks/run.py; --render rewrites it from results.json)
bench: install
	$(PY) benchmarks/run.py

# tutorials' figures are drawn by their own code during the build; their code blocks run in tests/test_docs.py
docs: install
	$(PY) -m sphinx -W --keep-going -q -b html docs docs/_build/html

MUTATION_STAMP := $(VENV)/.mutation-deps-installed
$(MUTATION_STAMP): requirements-mutation.txt | $(DEPS_STAMP)
	$(PIP) install --quiet -r requirements-mutation.txt
	touch $@

# every mutant of gtc/paper/rules.py against tests/test_verdicts.py and test_adaptation_verdicts.py; fails below 90 % killed
mutation: install $(MUTATION_STAMP)
	$(PY) tests/mutation/run.py --min-score 0.9

clean:
	rm -rf build docs/_build
