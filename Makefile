# hoisttwin — the two commands of the README. Both create .venv at the repo root when missing
# and install the package with its dependencies into it first.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.hoisttwin-installed
OUT    := outputs

.PHONY: run test test-all lint bench convergence clean gl browser docs

$(STAMP): pyproject.toml
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev]'
	@touch $(STAMP)

# The main job: the three thesis load cases on the MuJoCo twin (plus the analytic model for
# the cross-check), the replication, report and animation, and the EN 81-50 traction tests,
# written under outputs/.
run: $(STAMP) gl
	$(PY) tools/run_thesis.py --out $(OUT)
	$(VENV)/bin/hoisttwin render --run $(OUT)/case1-mujoco --exaggerate 100 --stills 4 \
		--overwrite --out $(OUT)/case1-mujoco/animation.mp4
	$(VENV)/bin/hoisttwin traction-tests --quiet --overwrite --out $(OUT)/traction-tests

# Tests on every core (pytest-xdist; -n auto is 2 workers on a 2-core machine), each limited to
# the timeout of pyproject.toml. Two tiers: `make test` is the quick one (everything not marked
# slow, 1.5–2 min on this 2-core machine); `make test-all` runs it, then the slow tier (long
# simulations, the wheel build, full renders, the signal tests, the notebooks; ~6 min more): everything.
test: $(STAMP) gl browser
	$(PY) -m pytest -q -n auto -m "not slow"

test-all: test
	$(PY) -m pytest -q -n auto -m slow

# Off-screen OpenGL for rendering (Debian package libosmesa6), installed when missing and
# when we may (root with apt-get); otherwise the render step says what to install.
gl:
	@ldconfig -p | grep -q libOSMesa || ldconfig -p | grep -q libEGL.so || \
	  { command -v apt-get >/dev/null && [ "$$(id -u)" = 0 ] && \
	    apt-get update -q && DEBIAN_FRONTEND=noninteractive apt-get install -y -q \
	      --no-install-recommends libosmesa6; } || \
	  echo "note: no off-screen OpenGL found; install libosmesa6 for 'hoisttwin render'"

# The docs site (mkdocs.yml, docs/development.md) into site/; --strict: any warning (a broken
# link or anchor, a page missing from the nav, a docstring it cannot render) fails it. Not
# --quiet: mkdocs 1.6 counts only the warnings it prints.
docs: $(STAMP)
	NO_MKDOCS_2_WARNING=1 $(VENV)/bin/mkdocs build --strict

# A headless browser for the viewer's page tests (tests/test_viewer.py; Debian package
# chromium), installed when missing and when we may; otherwise those tests are skipped.
browser:
	@command -v chromium >/dev/null || command -v chromium-browser >/dev/null || \
	  { command -v apt-get >/dev/null && [ "$$(id -u)" = 0 ] && \
	    apt-get update -q && DEBIAN_FRONTEND=noninteractive apt-get install -y -q \
	      --no-install-recommends chromium; } || \
	  echo "note: no Chromium found; install chromium for the viewer's browser tests"

lint: $(STAMP)
	$(VENV)/bin/ruff check src tests tools

bench: $(STAMP)
	$(PY) tools/bench.py --out docs/benchmarks.md

convergence: $(STAMP)
	$(PY) tools/convergence.py --out docs/convergence.md

clean:
	rm -rf $(OUT)/case* $(OUT)/thesis* $(OUT)/traction-tests
