# eadrc — set-up, tests, demo and benchmarks. Every target creates .venv and installs into it when needed.
# The environment is installed from requirements.lock (exact versions); `make lock` adds what pyproject.toml
# newly asks for and keeps every existing pin, `make lock-upgrade` moves every pin to the newest in its range.
PY      ?= python3
VENV    := .venv
BIN     := $(VENV)/bin
STAMP   := $(VENV)/.installed
LOCK    := requirements.lock
PIP     := pip==26.0.1
PIPTOOLS := pip-tools==7.6.2

.PHONY: demo test test-fast test-browser bench lint lock lock-upgrade clean pil lab deps

$(STAMP): pyproject.toml $(LOCK)
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet '$(PIP)'
	$(BIN)/python -m pip install --quiet -r $(LOCK)
	$(BIN)/python -m pip install --quiet --no-deps --no-build-isolation -e .
	touch $(STAMP)

# pip-tools runs in a venv of its own, so the lock never depends on what the project venv holds
PIPCOMPILE := .venv-lock/bin/pip-compile --quiet --extra test --strip-extras --allow-unsafe --no-emit-index-url \
	--no-emit-find-links --output-file $(LOCK)

.venv-lock/bin/pip-compile:
	test -x .venv-lock/bin/python || $(PY) -m venv .venv-lock
	.venv-lock/bin/python -m pip install --quiet '$(PIP)' '$(PIPTOOLS)'

lock: .venv-lock/bin/pip-compile
	$(PIPCOMPILE) pyproject.toml

lock-upgrade: .venv-lock/bin/pip-compile
	$(PIPCOMPILE) --upgrade pyproject.toml

demo: $(STAMP)
	$(BIN)/eadrc demo

test: $(STAMP)
	$(BIN)/python -m ruff check .
	$(BIN)/python -m pytest -m "not browser"

test-fast: $(STAMP)
	$(BIN)/python -m pytest -m 'not slow and not browser'

# the notebooks in JupyterLab in headless Chromium (Debian's chromium and chromium-driver; CI installs them)
test-browser: $(STAMP)
	$(BIN)/python -m pytest -m browser tests/browser

bench: $(STAMP)
	@for f in tests/bench/bench_*.py; do echo "== $$f"; $(BIN)/python $$f || exit 1; done

# processor-in-the-loop: the generated float controllers on QEMU's Cortex-M4F (mps2-an386), bit for bit
pil: $(STAMP)
	@$(BIN)/python tests/bench/bench_pil.py --strict

# the notebooks in JupyterLab (the interactive tuning notebook needs a live kernel); Jupyter refuses root
# without --allow-root, so it is given when make runs as root (a container)
lab: $(STAMP)
	$(BIN)/jupyter lab notebooks/ $(if $(filter 0,$(shell id -u)),--allow-root)

# the Debian packages of the C checks (gcc, valgrind, gcc-arm-none-eabi, libnewlib-arm-none-eabi,
# qemu-system-arm, cppcheck): those missing, with apt-get (sudo when not root); .ci/run uses it too
deps:
	.ci/deps

lint: $(STAMP)
	$(BIN)/python -m ruff check .

clean:
	rm -rf $(VENV) .venv-lock build *.egg-info
