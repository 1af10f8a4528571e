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

.PHONY: demo test test-fast test-browser test-kernels bench lint lock lock-upgrade clean pil lab deps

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

# --durations: the 30 slowest tests in the output; build/test-report.xml: every test's time, which
# tests/bench/slow_marks.py compares with the slow marks
test: $(STAMP)
	$(BIN)/python -m ruff check .
	mkdir -p build
	$(BIN)/python -m pytest -m "not browser" --durations=30 --junitxml=build/test-report.xml

test-fast: $(STAMP)
	$(BIN)/python -m pytest -m 'not slow and not browser'

# the notebooks in JupyterLab in headless Chromium (Debian's chromium and chromium-driver; CI installs them)
test-browser: $(STAMP)
	$(BIN)/python -m pytest -m browser tests/browser

# The numerics-sensitive tests, those that compare with a stored reference (Exp1-Exp4 baseline, the paper grid's
# margins, the recorded tunings, the notebooks' outputs) and the margins against their independent paths, again
# under OpenBLAS kernels other than the machine's own and with one thread: a reference must not depend on the CPU
# that recorded it. Prescott runs on every x86-64, Haswell only where /proc/cpuinfo lists avx2 (a kernel the CPU
# lacks, such as SkylakeX without AVX-512, dies on an illegal instruction, so none is forced); elsewhere (not
# x86-64) only the one-thread run. .ci/run calls it after make test.
KERNEL_TESTS := tests/test_experiments.py tests/test_numeric_design.py tests/test_margins.py tests/test_notebooks.py \
    tests/test_tune.py::test_ecp205a_through_the_general_path_gives_the_recorded_tuning \
    tests/test_tune.py::test_cli_tune_on_the_default_plant_gives_the_recorded_tuning
test-kernels: $(STAMP)
	@runs=""; \
	if [ "$$(uname -m)" = x86_64 ]; then \
	  runs="OPENBLAS_CORETYPE=Prescott"; \
	  if grep -qw avx2 /proc/cpuinfo; then runs="$$runs OPENBLAS_CORETYPE=Haswell"; \
	  else echo "test-kernels: the CPU has no AVX2, the Haswell kernel is not run"; fi; \
	fi; \
	for r in $$runs OMP_NUM_THREADS=1,OPENBLAS_NUM_THREADS=1; do \
	  echo "== test-kernels: $$r"; t0=$$(date +%s); \
	  env $$(echo $$r | tr , ' ') $(BIN)/python -m pytest -q -p no:cacheprovider $(KERNEL_TESTS) || exit 1; \
	  echo "== test-kernels: $$r passed in $$(( $$(date +%s) - t0 )) s"; \
	done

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
