# Two set-up commands work on a fresh machine: `make hil` and `make test`.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: hil test test-e2e bench rt-tests golden cgen clean sysdeps test-vcan bench-vcan fuzz mcu-sysdeps test-mcu \
        coverage-c governor-fw-c

# System packages: iproute2 (ip, for the private network namespace of the
# udp_multicast bus), util-linux (unshare), a C compiler for the C reference.
sysdeps:
	@command -v ip >/dev/null 2>&1 && command -v unshare >/dev/null 2>&1 && command -v cc >/dev/null 2>&1 || \
	  { apt-get update && apt-get install -y --no-install-recommends iproute2 util-linux gcc libc6-dev; }

$(STAMP): pyproject.toml | sysdeps
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

hil: $(STAMP)
	$(VENV)/bin/hil-bench run configs/scenarios/default.toml --out runs/default --force

# The C firmware as a Linux SocketCAN process (governor_fw/c/README.md, "The SocketCAN host build"):
# every room of governor_fw/c/ and gen/ with the host HAL and main of governor_fw/c/host/, built
# with the flags bit-exactness needs and the strict warnings of tests/support/c_build.py
# (tests/test_c_host.py pins the two lists together); objects and the program in build/c-host/.
# `hil-bench run ... --firmware c` starts it.
C_DIR          := governor_fw/c
C_HOST_BUILD   := build/c-host
GOVERNOR_FW_C  := $(C_HOST_BUILD)/governor-fw-c
C_HOST_CFLAGS  := -std=c99 -O2 -ffp-contract=off -Wall -Werror -Wextra -Wconversion -Wshadow \
                  -Wdouble-promotion -pedantic
C_HOST_VERSION := $(shell sed -n 's/^version = "\(.*\)"/\1/p' pyproject.toml)
C_HOST_SRCS    := $(wildcard $(C_DIR)/*.c) $(wildcard $(C_DIR)/gen/*.c) $(wildcard $(C_DIR)/host/*.c)
C_HOST_OBJS    := $(patsubst $(C_DIR)/%.c,$(C_HOST_BUILD)/obj/%.o,$(C_HOST_SRCS))

governor-fw-c: $(GOVERNOR_FW_C)

$(GOVERNOR_FW_C): $(C_HOST_OBJS)
	$(CC) $(C_HOST_OBJS) -o $@ -lm

$(C_HOST_BUILD)/obj/%.o: $(C_DIR)/%.c Makefile pyproject.toml
	@mkdir -p $(dir $@)
	$(CC) $(C_HOST_CFLAGS) -MMD -MP -I$(C_DIR) -I$(C_DIR)/host -DGFW_HOST_VERSION='"$(C_HOST_VERSION)"' -c $< -o $@

-include $(C_HOST_OBJS:.o=.d)

# The suite's Python processes (both workers and every process a test starts) keep the bytecode of
# the project's modules in __pycache__ (git ignores it), and pytest its assertion-rewritten test
# modules, even where the environment says PYTHONDONTWRITEBYTECODE: compiling every module again
# in each of some hundreds of process start-ups and rewriting every test file in each worker's
# collection costs more CPU than many tests.
TEST_ENV := PYTHONDONTWRITEBYTECODE=
# worksteal: each worker takes half of the tests, and one that runs out takes half of what the
# other has left, so the multi-second bench runs do not leave one core idle at the end.
TEST_DIST := -n 2 --dist worksteal

# The host suite (docs/CONTRIBUTING.md, "The suite"); the socketcan-marked tests need a kernel with
# CAN and run in `make test-vcan`, the long end-to-end runs (e2e: every shipped scenario in one
# suite, identification through the bench, the duplicates of a full path that make test already
# takes once) in `make test-e2e`. The wallclock-marked tests (realtime runs judged on lateness and
# missed cycles) run after the parallel part, one at a time: beside the other worker's bench runs
# they were late for the suite's load, not the firmware's.
test: $(STAMP)
	$(TEST_ENV) $(PY) -m pytest $(TEST_DIST) -q -m "not socketcan and not e2e and not wallclock" --durations=10
	$(TEST_ENV) $(PY) -m pytest -n 0 -q -m "wallclock and not socketcan and not e2e" --durations=5

# The long end-to-end bench runs (minutes each); CI runs them after make test.
test-e2e: $(STAMP)
	$(TEST_ENV) $(PY) -m pytest $(TEST_DIST) -q -m "e2e and not socketcan" --durations=10

# Every socketcan-marked test on a real kernel vcan0: natively where vcan0 exists or can be
# created, else in the throwaway QEMU VM of scripts/vcan_vm.py (it installs qemu-system-x86,
# linux-image-amd64, busybox-static, can-utils, kmod and cpio when missing; see docs/VCAN.md).
# Only the files that say `mark.socketcan` are collected (collecting the whole suite takes
# minutes under emulation). pytest exit 5 (nothing collected) is a failure too.
VCAN_TIMEOUT ?= 3600
test-vcan: $(STAMP) governor-fw-c
	@files=$$(grep -l 'mark\.socketcan' tests/test_*.py); \
	  $(PY) scripts/vcan_vm.py run --timeout $(VCAN_TIMEOUT) -- \
	    $(PY) -m pytest -m socketcan -v -p no:cacheprovider --durations=20 $$files; rc=$$?; \
	  if [ $$rc -eq 5 ]; then echo "test-vcan: no socketcan-marked test was collected (pytest exit 5); fix: mark SocketCAN tests with pytest.mark.socketcan" >&2; exit 1; fi; \
	  exit $$rc

# Lockstep ticks/s over socketcan:vcan0 against udp_multicast in the vcan VM (boots it once).
bench-vcan: $(STAMP)
	$(PY) benchmarks/vcan_vm_loop.py

# Fuzzing of every decoder (tests/test_fuzz_decoders.py): FUZZ_CASES cases per decoder (make test
# runs the same tests with 100 each, seeded); prints cases and crashes per decoder, the report is
# runs/fuzz_report.jsonl. Not part of make test (about half an hour at 100,000 on one core).
FUZZ_CASES ?= 100000
fuzz: $(STAMP)
	@mkdir -p runs; rm -f runs/fuzz_report.jsonl
	FUZZ_CASES=$(FUZZ_CASES) FUZZ_REPORT=runs/fuzz_report.jsonl $(PY) -m pytest -p no:xdist -p no:cacheprovider \
	  -q -s --timeout 0 tests/test_fuzz_decoders.py
	@$(PY) -c 'import json; rows = [json.loads(l) for l in open("runs/fuzz_report.jsonl")]; \
	  [print("%-22s %8d cases  %d crashes" % (r["decoder"], r["cases"], r["crashes"])) for r in rows]; \
	  print("%-22s %8d cases  %d crashes" % ("total", sum(r["cases"] for r in rows), sum(r["crashes"] for r in rows)))'

# The C kernels on microcontrollers: the Arm cross compiler (newlib for its C headers),
# QEMU's Arm system emulator and cppcheck (MISRA C:2012 addon), installed when missing.
mcu-sysdeps:
	@command -v arm-none-eabi-gcc >/dev/null 2>&1 && test -f /usr/lib/arm-none-eabi/include/math.h && \
	  command -v qemu-system-arm >/dev/null 2>&1 && command -v cppcheck >/dev/null 2>&1 || \
	  { apt-get update && apt-get install -y --no-install-recommends gcc-arm-none-eabi \
	      libnewlib-arm-none-eabi qemu-system-arm cppcheck; }

# Every kernel build (double, float32, Q2.29 integer-only) with the golden vectors, bare metal on
# emulated Cortex-M4F (mps2-an386) and Cortex-M0 (microbit) under QEMU, bit for bit; the whole
# firmware (every build row of scripts/mcu.py APP_BUILDS: double, float32) replayed against its
# golden frames on the Cortex-M4F and, built for the Cortex-M0, on mps2-an385's Cortex-M3 (it needs
# more than the microbit's 16 KiB RAM); what each build links (arm-none-eabi-nm); MISRA C:2012
# Required findings (scripts/mcu.py).
test-mcu: $(STAMP) mcu-sysdeps
	$(PY) scripts/mcu.py test

# Line coverage of the C firmware (gcov, gcovr): the C tests and the golden vectors with every C build
# a --coverage build, then `hil-bench run --core c` of every shipped scenario; per C file the lines run
# and every line not run (file:line and its text) in build/c_coverage.md. Minutes: not in make test.
coverage-c: $(STAMP)
	$(PY) scripts/c_coverage.py --out build/c_coverage.md

# cyclictest (Debian rt-tests): the operating system's own wake-up floor, printed by
# bench_realtime_jitter.py beside the firmware's, measured in the same run under the same hog.
rt-tests:
	@command -v cyclictest >/dev/null 2>&1 || { apt-get update && apt-get install -y --no-install-recommends rt-tests; }

# Each benchmark with its default arguments; the realtime one under the CPU hog for
# BENCH_RT_SECONDS s (600 for the issue's 10-minute goal: make bench BENCH_RT_SECONDS=600).
BENCH_RT_SECONDS ?= 60
bench: $(STAMP) rt-tests
	@for f in benchmarks/bench_*.py; do echo "== $$f"; args=""; \
	  case $$f in */bench_realtime_jitter.py) args="--seconds $(BENCH_RT_SECONDS) --hog";; esac; \
	  $(PY) $$f $$args || exit 1; done

# The C frame codec governor_fw/c/gen/governor_can.{h,c}, generated from configs/governor.dbc by
# cantools generate_c_source (checked in; tests/test_c_codec.py fails when it is out of date), and the
# C parameter table governor_fw/c/gfw_params_table.h from governor_fw/params/table.py
# (tests/test_c_params_image.py fails when it is out of date).
cgen: $(STAMP)
	$(PY) scripts/cgen.py
	$(PY) scripts/gen_c_params.py

# ... and the whole firmware's golden frames: a lockstep bench run of tests/golden/app_loop.toml
# (the Python firmware) recorded into tests/golden/app_loop.json.gz, then as C arrays
# (tests/golden/c/app_loop.h) for the replay runner of make test-mcu (tests/golden/app_vectors.py).
golden: $(STAMP)
	$(PY) -m tests.golden.generate
	$(PY) -m tests.golden.default_trace
	$(PY) -m tests.golden.app_vectors

clean:
	rm -rf $(VENV) runs build *.egg-info
