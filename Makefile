# Quetzal: the two quick-start commands are `make demo` and `make test`.
# Everything is built from a fresh clone; Debian packages are installed when
# run as root (tools/ensure-deps.sh), Python packages go into .venv.

PYTHON  ?= python3
VENV    := .venv
PY      := $(VENV)/bin/python
BUILD   := build
JOBS    ?= $(shell nproc 2>/dev/null || echo 2)
# The shared BROAD trials (CC BY 4.0) for the attitude benchmark and tests, beside the clone in
# ../shared/data/broad, or wherever BROAD=DIR says; QZ_BROAD_DIR for pytest.
BROAD   ?= ../shared/data/broad
export QZ_BROAD_DIR ?= $(abspath $(BROAD))

CORE_SOURCES := $(wildcard firmware/include/quetzal/*.h firmware/src/*.c firmware/src/*.h sim/include/qzsim/*.h sim/src/*.c sim/src/*.h tools/mavgen.py)
PY_SOURCES   := pyproject.toml setup.py $(wildcard python/quetzal/*.py python/quetzal/*/*.py)

.PHONY: demo calibrated-demo test bench deps venv c-test arm-test qemu-flight py-test lint clean

# The paper's workflow: its numbers, then its experiments on the virtual test stand.
# (--force: a second `make demo` replaces the first one's outputs instead of refusing them.)
PAPER_SCENARIOS := paper-rate-table paper-verification paper-open-loop-stand
demo: deps venv
	$(VENV)/bin/quetzal paper --out out/paper --force
	for s in $(PAPER_SCENARIOS); do \
	    $(VENV)/bin/quetzal sim scenarios/$$s.toml --out out/sim/$$s --force || exit 1; \
	done
	$(MAKE) --no-print-directory calibrated-demo

# Calibrate the whole IMU, then verify: the paper's rate-table run (scenarios/paper-rate-table.toml,
# 10 Hz, 0-50 deg/s in 5 deg/s steps) about x, y and z -> the paper's fit of each axis; six 10 s
# rest positions (x, -x, y, -y, z, -z up) on the same table, logged at the 1 kHz of the flight
# firmware so that the sensor noise dithers the 10-bit ADC -> the six-position accelerometer fit;
# both -> firmware parameters -> the paper's verification run (Figs 11-12), and last the paper's
# stand test flown closed loop in STABILIZED with that calibration (docs/modes.md). The variants
# are --set overrides of the one documented scenario, not copies of it.
CAL_OUT  := out/calibrated
ACC_UP   := +x -x +y -y +z -z
ACC_REST := --set 'mount.profile=[{t_s = 0.0, rate_dps = 0.0}]' --set scenario.duration_s=10 \
            --set firmware.rate_hz=1000 --set scenario.log_rate_hz=100
calibrated-demo: venv
	for a in x y z; do \
	    $(VENV)/bin/quetzal sim scenarios/paper-rate-table.toml --set mount.table_axis_body=$$a \
	        --out $(CAL_OUT)/rate-table-$$a --no-plots --force > /dev/null || exit 1; \
	done
	for a in $(ACC_UP); do \
	    $(VENV)/bin/quetzal sim scenarios/paper-rate-table.toml --set mount.table_axis_body=$${a#+} $(ACC_REST) \
	        --out $(CAL_OUT)/acc-rest$$a --no-plots --force > /dev/null || exit 1; \
	done
	$(VENV)/bin/quetzal calibrate gyro $(CAL_OUT)/rate-table-x/log.npz $(CAL_OUT)/rate-table-y/log.npz \
	    $(CAL_OUT)/rate-table-z/log.npz --model paper --out $(CAL_OUT)/gyro.json --plot $(CAL_OUT)/gyro.png --force
	$(VENV)/bin/quetzal calibrate acc $(foreach a,$(ACC_UP),$(CAL_OUT)/acc-rest$(a)/log.npz) \
	    --model full --out $(CAL_OUT)/acc.json --plot $(CAL_OUT)/acc.png --force
	$(VENV)/bin/quetzal params $(CAL_OUT)/gyro.json --acc $(CAL_OUT)/acc.json --out $(CAL_OUT)/params.json --force
	$(VENV)/bin/quetzal sim scenarios/paper-verification.toml --params $(CAL_OUT)/params.json \
	    --out $(CAL_OUT)/verification --force
	$(VENV)/bin/quetzal sim scenarios/stand-stabilized.toml --params $(CAL_OUT)/params.json \
	    --out $(CAL_OUT)/stand-stabilized --force

test: deps lint c-test arm-test fuzz-smoke py-test

bench: venv arm-build $(VENV)/.rotorpy $(VENV)/.attitude-peers $(VENV)/.imucal
	$(VENV)/bin/quetzal bench core --arm-build $(BUILD)/arm
	firmware/port/qemu-m4/run-qemu.sh --icount $(BUILD)/arm/bench_m4
	$(VENV)/bin/quetzal bench sim
	mkdir -p out/bench
	@if [ -d "$(BROAD)" ]; then \
	    echo "$(VENV)/bin/quetzal bench attitude --data $(BROAD) --json out/bench/attitude.json --plot out/bench/attitude.png --force"; \
	    $(VENV)/bin/quetzal bench attitude --data "$(BROAD)" --json out/bench/attitude.json --plot out/bench/attitude.png --force && \
	    echo "$(VENV)/bin/quetzal bench attitude-budget --data $(BROAD) --json out/bench/attitude-budget.json --force" && \
	    $(VENV)/bin/quetzal bench attitude-budget --data "$(BROAD)" --json out/bench/attitude-budget.json --force; \
	else echo "skipping bench attitude and attitude-budget: no BROAD trials at $(BROAD) (make bench BROAD=DIR)"; fi
	$(VENV)/bin/quetzal bench calib --json out/bench/calib.json --force
	$(VENV)/bin/quetzal bench link --json out/bench/link.json --force
	$(VENV)/bin/quetzal bench control --json out/bench/control.json --force

# RotorPy is only the sim bench's peer, so only `make bench` installs it.
$(VENV)/.rotorpy: $(VENV)/.installed
	$(PY) -m pip install -q rotorpy
	touch $@

# VQF and Fusion are only the attitude bench's peers, so only `make bench` installs them.
$(VENV)/.attitude-peers: $(VENV)/.installed
	$(PY) -m pip install -q vqf imufusion
	touch $@

# imucal is only the calibration bench's peer, so only `make bench` installs it.
$(VENV)/.imucal: $(VENV)/.installed
	$(PY) -m pip install -q imucal
	touch $@

deps:
	@tools/ensure-deps.sh

# The package (with the cffi-compiled core) is reinstalled whenever a core or
# package source changes, so a header change that breaks the binding fails here.
venv: $(VENV)/.installed
$(VENV)/.installed: $(CORE_SOURCES) $(PY_SOURCES)
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[test]'
	@# The editable install compiles quetzal._core afresh on every run and copies
	@# it into python/quetzal/. A declared-but-undefined function still links (an
	@# extension may leave symbols for the interpreter), so import it here.
	cd / && $(CURDIR)/$(PY) -c "import quetzal.core"
	touch $@

# Host builds of the core and of the simulator, with their C tests, under AddressSanitizer and UBSan.
c-test: venv
	cmake -S firmware -B $(BUILD)/host -G Ninja -DCMAKE_BUILD_TYPE=Debug -DQZ_SANITIZE=ON $(QZ_CMAKE_PYTHON)
	cmake --build $(BUILD)/host -j $(JOBS)
	ctest --test-dir $(BUILD)/host --output-on-failure
	cmake -S sim -B $(BUILD)/sim-host -G Ninja -DCMAKE_BUILD_TYPE=Debug -DQZ_SANITIZE=ON $(QZ_CMAKE_PYTHON)
	cmake --build $(BUILD)/sim-host -j $(JOBS)
	ctest --test-dir $(BUILD)/sim-host --output-on-failure

# Cortex-M4F cross-build, mechanical checks on the core objects, C tests under QEMU.
arm-build: venv
	cmake -S firmware -B $(BUILD)/arm -G Ninja -DCMAKE_BUILD_TYPE=MinSizeRel $(QZ_CMAKE_PYTHON) \
	      -DCMAKE_TOOLCHAIN_FILE=$(CURDIR)/firmware/cmake/arm-none-eabi.cmake
	cmake --build $(BUILD)/arm -j $(JOBS)

arm-test: arm-build
	tools/check-arm-objects.sh $(BUILD)/arm
	ctest --test-dir $(BUILD)/arm --output-on-failure

# The whole flight firmware on the emulated board, MAVLink on TCP port QEMU_FLIGHT_PORT (connect
# QGroundControl or `mavproxy.py --master tcp:127.0.0.1:5760`); parameters persist in
# QEMU_FLIGHT_PARAMS. Runs until Ctrl-C.
QEMU_FLIGHT_PORT   ?= 5760
QEMU_FLIGHT_PARAMS ?= out/qemu-flight/params.bin
qemu-flight: arm-build
	mkdir -p $(dir $(QEMU_FLIGHT_PARAMS))
	firmware/port/qemu-m4/run-flight.sh --tcp $(QEMU_FLIGHT_PORT) --params $(QEMU_FLIGHT_PARAMS) \
	    $(BUILD)/arm/qz_flight_qemu.elf

# QZ_REQUIRE_ARM=1: the tests of the ARM image under QEMU (test_qemu_flight.py) fail instead of
# skipping when the image or QEMU is missing, so a broken ARM build cannot pass unnoticed.
py-test: venv arm-build $(VENV)/.mavproxy
	QZ_REQUIRE_ARM=1 $(PY) -m pytest -q --strict-markers python/tests

# ruff (pinned in the [test] extra, rules in pyproject.toml): pyflakes, pycodestyle, import order,
# bugbear. The import layers themselves are python/tests/test_import_layers.py's.
lint: venv
	$(VENV)/bin/ruff check python tools

# MAVProxy is only the SITL tests' third-party ground station, so only the tests install it.
$(VENV)/.mavproxy: $(VENV)/.installed
	$(PY) -m pip install -q MAVProxy
	touch $@

# ---------------------------------------------------------------- MAVLink link: mavgen, fuzzing
# The firmware's MAVLink headers are generated by pymavlink's mavgen (tools/mavgen.py) in each
# build directory; the CMake builds get the .venv's Python, which has pymavlink.
QZ_CMAKE_PYTHON = -DQZ_PYTHON=$(abspath $(PY))
FUZZ_BUILD  := $(BUILD)/fuzz
FUZZ_CORPUS := $(FUZZ_BUILD)/corpus
FUZZ_RUNS   ?= 20000
.PHONY: fuzz-build fuzz-smoke fuzz

# libFuzzer with clang, ASan and UBSan (firmware/fuzz/): bytes through qz_node_step over many ticks.
fuzz-build: venv
	@# Optimised (with the sanitizers still on): ten times the runs per second of -O0.
	cmake -S firmware -B $(FUZZ_BUILD) -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_C_COMPILER=clang \
	      -DQZ_FUZZ=ON $(QZ_CMAKE_PYTHON)
	cmake --build $(FUZZ_BUILD) -j $(JOBS) --target fuzz_node fuzz_frame fuzz_corpus
	rm -rf $(FUZZ_CORPUS) && mkdir -p $(FUZZ_CORPUS)
	$(FUZZ_BUILD)/fuzz/fuzz_corpus $(FUZZ_CORPUS)

# A short seeded run of each target for make test; make fuzz runs each for FUZZ_SECONDS (default
# 10 minutes). fuzz_node: no crash, no motor moves under signing; fuzz_frame: the framing property
# (every frame after any garbage found, the framer equal to a reference).
fuzz-smoke: fuzz-build
	$(FUZZ_BUILD)/fuzz/fuzz_node -runs=$(FUZZ_RUNS) -seed=1 -max_len=4096 $(FUZZ_CORPUS)
	$(FUZZ_BUILD)/fuzz/fuzz_frame -runs=$(FUZZ_RUNS) -seed=1 -max_len=4096 $(FUZZ_CORPUS)

FUZZ_SECONDS ?= 600
fuzz: fuzz-build
	mkdir -p $(FUZZ_BUILD)/found $(FUZZ_BUILD)/found-frame
	$(FUZZ_BUILD)/fuzz/fuzz_node -max_total_time=$(FUZZ_SECONDS) -max_len=4096 \
	    -artifact_prefix=$(FUZZ_BUILD)/found/ $(FUZZ_BUILD)/found $(FUZZ_CORPUS)
	$(FUZZ_BUILD)/fuzz/fuzz_frame -max_total_time=$(FUZZ_SECONDS) -max_len=4096 \
	    -artifact_prefix=$(FUZZ_BUILD)/found-frame/ $(FUZZ_BUILD)/found-frame $(FUZZ_CORPUS)

clean:
	rm -rf $(BUILD) out
