# robdvt: `make demo` and `make test` are the two commands; both run the same idempotent set-up.
SHELL := /bin/bash
.DEFAULT_GOAL := demo

APT_PACKAGES := build-essential cmake pkg-config git iproute2 util-linux \
  libeigen3-dev liborocos-kdl-dev libkdl-parser-dev liburdfdom-dev libmujoco-dev \
  libyaml-cpp-dev liblcm-dev liblcm-bin liblcm-java libjchart2d-java default-jdk-headless \
  libosmesa6-dev libgl-dev libglib2.0-dev libqhull-dev libgtest-dev libbenchmark-dev libssl-dev python3-dev \
  python3-ament-package libglfw3-dev xvfb xdotool libusb-1.0-0 chromium
VENV := .venv
PYTHON := $(VENV)/bin/python
BUILD := build
JOBS ?= 2
OUT ?= out

.PHONY: setup apt venv build demo test test-fast test-faults test-cpp test-python lint bench spy clean

setup: apt venv build

# Debian packages: apt-get only when one is missing.
apt:
	@missing=$$(dpkg-query -W -f='$${Status} $${Package}\n' $(APT_PACKAGES) 2>/dev/null | \
	  awk '$$3 == "installed" {print $$4}' | sort | comm -13 - <(tr ' ' '\n' <<< "$(APT_PACKAGES)" | grep . | sort)); \
	if [ -n "$$missing" ]; then \
	  echo "setup: installing Debian packages:" $$missing; \
	  apt-get update -q && DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends $$missing; \
	else echo "setup: Debian packages present"; fi

# Python virtual environment; reinstalled only when pyproject.toml changes.
venv: $(VENV)/.installed
$(VENV)/.installed: pyproject.toml
	@test -x $(PYTHON) || python3 -m venv $(VENV)
	$(PYTHON) -m pip install -q --upgrade "pip>=23" "setuptools>=68" wheel
	$(PYTHON) -m pip install -q --no-build-isolation -e ".[dev]"
	touch $@

# CMake build (Release), with the venv's pybind11 (NumPy 2 support). Generated LCM Python types
# are put on the venv's path by a .pth file.
build: apt venv
	@test -f $(BUILD)/CMakeCache.txt || cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release \
	  -DPython_EXECUTABLE=$(abspath $(PYTHON)) -Dpybind11_DIR="$$($(PYTHON) -m pybind11 --cmakedir)"
	cmake --build $(BUILD) -j$(JOBS)
	@echo "$(abspath $(BUILD))/lcmgen/python" > \
	  "$$($(PYTHON) -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')/robdvt_lcmgen.pth"

# The whole DVT exam on the default phantom (autonomous): out/demo/report.html.
demo: setup
	$(VENV)/bin/robdvt exam --out $(OUT)/demo

test: setup test-cpp test-python lint

# The inner loop: the unit tests of both languages (ctest label `unit`: tests/cpp/control and
# tests/cpp/lcm; pytest without the real-process tests).
test-fast: setup
	ctest --test-dir $(BUILD) --output-on-failure -j$(JOBS) -L unit
	$(VENV)/bin/pytest -q -n $(JOBS) -m "not process"

test-cpp:
	ctest --test-dir $(BUILD) --output-on-failure -j$(JOBS)

# pytest exits 5 when it collected no test: that fails here like any other failure.
# PYTEST_WORKERS > 1 runs the tests on that many pytest-xdist workers (real-process tests first;
# an idle worker takes tests queued on a busy one: --dist worksteal). One by default: three on
# 2 cores starve the real-time tests' seg serve (docs/results.md, "The test suite in parallel").
# The fault matrix's cases beyond one per workflow and killed process (marker fault_matrix) are
# left out here: `make test-faults` runs the whole matrix.
PYTEST_WORKERS ?= 1
test-python:
	$(VENV)/bin/pytest -q -n $(PYTEST_WORKERS) --dist worksteal -m "not fault_matrix"

# Every workflow (sweep, exam, plan) with its controller or seg serve SIGKILLed in every phase.
test-faults: setup
	$(VENV)/bin/pytest -q tests/python/test_workflow_kills_lcm.py

# Benchmarks (not tests): each writes out/bench/NAME.json and prints its docs/results.md table line.
bench: setup
	$(PYTHON) bench/bench_loop.py --json $(OUT)/bench/loop.json
	$(PYTHON) bench/bench_path.py --json $(OUT)/bench/path.json
	$(PYTHON) bench/bench_render.py --json $(OUT)/bench/render.json
	$(PYTHON) bench/bench_sensors.py --json $(OUT)/bench/sensors.json
	$(PYTHON) bench/bench_segmentation.py --json $(OUT)/bench/segmentation.json

# lcm-spy with the robdvt types (Debian's lcm-spy script neither takes extra jars nor runs on
# Java 17, which dropped its -Xincgc). Needs a display; run it in the namespace of the controller.
spy: build
	java -Djava.net.preferIPv4Stack=true -cp /usr/share/java/lcm.jar:/usr/share/java/jchart2d.jar:$(BUILD)/robdvt_lcm.jar lcm.spy.Spy

lint: venv
	$(VENV)/bin/ruff check python tests/python bench

clean:
	rm -rf $(BUILD) $(OUT)
