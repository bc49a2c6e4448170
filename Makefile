# botlab: `make run` and `make test` do all set-up on a fresh machine.
# Everything Python lives in .venv; the C tests build in build/c, their
# sanitizer build in build/asan, the fuzz harnesses in build/fuzz.

PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
PIP := $(VENV)/bin/pip
BOTLAB := $(VENV)/bin/botlab
CBUILD := build/c
ASAN_BUILD := build/asan

# Sources whose change means the extension (or the generated LCM types) must be rebuilt.
NATIVE_SOURCES := $(shell find core sim src/botlab/_ext lcmtypes -name '*.c' -o -name '*.h' -o -name '*.cpp' -o -name '*.lcm' -o -name 'CMakeLists.txt' 2>/dev/null) CMakeLists.txt
# The editable install maps the Python files it knew of: a new one needs a reinstall.
PYTHON_SOURCES := $(shell find src/botlab -name '*.py' -o -name '*.toml' -o -name '*.txt' 2>/dev/null)

# Debian packages, as PACKAGE:PROBE (tools/apt-install.sh installs those whose
# probe fails, with sudo when not root).  Each target asks only for its own:
# `make run` needs neither GoogleTest nor Chromium nor a cross compiler.
APT_INSTALL := tools/apt-install.sh
PY_INCLUDE := $(shell $(PYTHON) -c "import sysconfig; print(sysconfig.get_paths()['include'])" 2>/dev/null)
# The lcm wheel's extension links the system's GLib (a clean bookworm root has none:
# `make fresh-check`); probed where the dynamic linker finds it.
GLIB_SO := $(or $(firstword $(filter %/libglib-2.0.so.0,$(shell /sbin/ldconfig -p 2>/dev/null))),/nonexistent/libglib-2.0.so.0)
RUN_DEBS := cmake:cmake ninja-build:ninja g++:g++ python3-venv:py:ensurepip python3-dev:$(PY_INCLUDE)/Python.h \
  libglib2.0-0:$(GLIB_SO)
TEST_DEBS := libgtest-dev:/usr/include/gtest/gtest.h
CHROMIUM_DEBS := chromium:/usr/bin/chromium
ARM_DEBS := gcc-arm-none-eabi:arm-none-eabi-gcc libnewlib-arm-none-eabi:/usr/lib/arm-none-eabi/newlib/nano.specs
# The board image's Rust: Debian's rustc-web (bookworm-security), which builds
# core for thumbv6m from rust-web-src (docs/firmware.md, "Build").  Probed by
# path: a rustup toolchain earlier on PATH is not the one the image needs.
RUST_DEBS := rustc-web:/usr/bin/rustc cargo-web:/usr/bin/cargo \
  rust-web-src:/usr/lib/rustlib/src/rust/library/core/Cargo.toml
# The emulator that runs the image in the tests (firmware/emulator, rp2040js).
NODE_DEBS := nodejs:node npm:npm
EMULATOR := firmware/emulator
# libFuzzer ships in compiler-rt; its path is only known once clang is there
# (before that the probe fails and both packages install together).
FUZZER_RT = $(shell clang --print-runtime-dir 2>/dev/null)/libclang_rt.fuzzer-$(shell uname -m).a
CLANG_DEBS = clang:clang libclang-rt-dev:$(FUZZER_RT)

.PHONY: run test ctest asan-ctest pytest bench install system-deps test-deps chromium clang clean help

help:
	@echo "make run    - build everything and run the lab into report/"
	@echo "make test   - build everything, run the C tests (ctest, and again under ASan+UBSan),"
	@echo "              a short fuzz smoke, and pytest"
	@echo "make fuzz   - run each fuzz harness for FUZZ_SECONDS (default 60) seconds"
	@echo "make bench  - benchmarks (never part of the tests)"

run: install
	$(BOTLAB) lab --robot mbot-105 --out report

test: ctest asan-ctest fuzz-smoke pytest

# pytest runs after the C tests so the output ends with pytest's summary line;
# the sanitizer build and the fuzz smoke precede it only under `make test`,
# so `make pytest` alone stays as quick as it was.
pytest: ctest
ifneq ($(filter test,$(MAKECMDGOALS)),)
pytest: asan-ctest fuzz-smoke
endif

system-deps: $(VENV)/.system-deps
$(VENV)/.system-deps:
	@PYTHON=$(PYTHON) $(APT_INSTALL) $(RUN_DEBS)
	@mkdir -p $(VENV) && touch $@

# Probed on every use (a few file tests): GoogleTest is only for the C tests.
test-deps:
	@$(APT_INSTALL) $(TEST_DEBS)

$(VENV)/.deps: pyproject.toml $(VENV)/.system-deps
	[ -x $(PY) ] || $(PYTHON) -m venv $(VENV)
	$(PIP) install -q --disable-pip-version-check $$($(PY) tools/requirements.py build runtime test)
	touch $@

install: $(VENV)/.installed
$(VENV)/.installed: $(VENV)/.deps $(NATIVE_SOURCES) $(PYTHON_SOURCES) pyproject.toml
	$(PIP) install -q --disable-pip-version-check --no-build-isolation --no-deps -e .
	touch $@

$(CBUILD)/build.ninja: $(VENV)/.system-deps CMakeLists.txt | test-deps
	cmake -S . -B $(CBUILD) -G Ninja -DCMAKE_BUILD_TYPE=Release -DBOTLAB_BUILD_TESTS=ON >/dev/null

ctest: $(CBUILD)/build.ninja
	cmake --build $(CBUILD)
	ctest --test-dir $(CBUILD) --output-on-failure -j2

# The same tests under AddressSanitizer + UndefinedBehaviorSanitizer (any
# report aborts its test).  core and sim at -O1, the GoogleTest sources at
# -O0, line tables only: a fresh build takes a quarter of -O2 -g's time.
$(ASAN_BUILD)/build.ninja: $(VENV)/.system-deps CMakeLists.txt | test-deps
	cmake -S . -B $(ASAN_BUILD) -G Ninja -DCMAKE_BUILD_TYPE=Debug -DCMAKE_C_FLAGS_DEBUG="-O1 -g1" \
	  -DCMAKE_CXX_FLAGS_DEBUG="-O0 -g1" -DBOTLAB_BUILD_TESTS=ON -DBOTLAB_SANITIZE=ON >/dev/null

asan-ctest: $(ASAN_BUILD)/build.ninja
	cmake --build $(ASAN_BUILD)
	@echo "== ctest under -fsanitize=address,undefined ($(ASAN_BUILD))"
	ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1 \
	  ctest --test-dir $(ASAN_BUILD) --output-on-failure -j2

pytest: install chromium arm-toolchain firmware emulator
	$(PY) -m pytest

bench: install firmware emulator
	$(PIP) install -q --disable-pip-version-check $$($(PY) tools/requirements.py bench)
	@set -e; for b in bench/bench_*.py; do echo "== $$b"; $(PY) "$$b"; done

# Headless browser for tests/test_report_browser.py (the report must render offline).
chromium:
	@$(APT_INSTALL) $(CHROMIUM_DEBS)

# Cross build of core for the RP2040 (firmware/Makefile; docs/firmware.md).
# The toolchain is installed only when the compiler or newlib-nano is missing.
.PHONY: arm-toolchain rust-toolchain firmware emulator
arm-toolchain:
	@$(APT_INSTALL) $(ARM_DEBS)
rust-toolchain:
	@$(APT_INSTALL) $(RUST_DEBS)

# rp2040js, pinned by the lock file (npm ci); reinstalled when the lock changes.
emulator: $(EMULATOR)/node_modules/.installed
$(EMULATOR)/node_modules/.installed: $(EMULATOR)/package-lock.json $(EMULATOR)/package.json
	@$(APT_INSTALL) $(NODE_DEBS)
	cd $(EMULATOR) && npm ci --no-audit --no-fund --loglevel=error
	touch $@

# The image's config is generated from ROBOT (a profile's name or path, default
# mbot-105) and CALIBRATION (optional) by the venv's botlab:
#   make firmware ROBOT=mbot-26 CALIBRATION=cal.toml
# A path is made absolute here, since firmware/Makefile runs in firmware/.
fw_path = $(if $(wildcard $(1)),$(abspath $(1)),$(1))
# Two images: the bench's control-loop image (botlab_firmware.elf) and the
# board's (botlab-mbot.elf, botlab-mbot.uf2).
firmware: arm-toolchain rust-toolchain install
	$(MAKE) -C firmware all board PYTHON=$(abspath $(PY)) $(if $(ROBOT),ROBOT='$(call fw_path,$(ROBOT))') \
	  $(if $(CALIBRATION),CALIBRATION='$(call fw_path,$(CALIBRATION))')

# clang and libFuzzer, for the fuzz harnesses only.
clang:
	@$(APT_INSTALL) $(CLANG_DEBS)

# Fuzzing (fuzz/Makefile, fuzz/README.md): libFuzzer harnesses of core, atheris
# harnesses of the Python loaders.  Atheris goes into .venv pinned, and only
# here: it is neither a runtime nor a test dependency of the package.
FUZZ_SECONDS ?= 60
ATHERIS := atheris==3.0.0
.PHONY: fuzz fuzz-smoke fuzz-deps
$(VENV)/.fuzz-deps: $(VENV)/.installed
	$(PIP) install -q --disable-pip-version-check "$(ATHERIS)"
	touch $@
fuzz-deps: clang $(VENV)/.fuzz-deps

fuzz: fuzz-deps
	@$(MAKE) --no-print-directory -k -C fuzz run FUZZ_SECONDS=$(FUZZ_SECONDS) PYTHON=$(abspath $(PY))

# make test's share: every seed, every kept finding, and 2 s of fuzzing each.
fuzz-smoke: fuzz-deps
	@rm -rf build/fuzz/smoke-corpus
	@$(MAKE) --no-print-directory -k -C fuzz run FUZZ_SECONDS=2 PYTHON=$(abspath $(PY)) \
	  CORPUS_OUT=$(abspath build/fuzz/smoke-corpus)

clean:
	rm -rf build $(VENV) report

# The README's two commands in a clean Debian bookworm root (debootstrap into
# build/fresh, a clean clone of HEAD, as root): tools/fresh-check.sh,
# docs/reliability.md "Fresh-machine check".  15-30 minutes; never part of `make test`.
.PHONY: fresh-check
fresh-check:
	tools/fresh-check.sh

# ---- mutation testing (issue 9; docs/reliability.md).  Never part of `make test`.
# mutate-py: mutmut (pinned, into .venv) over the Python experiment/analysis layer
# ([tool.mutmut] in pyproject.toml), in a scratch copy under build/mutate: the
# sources, the tests and the compiled botlab._core are copied there, and
# tools/mutmut_run.py lifts the editable install's import hook so that the tests
# import the mutants.  mutate-c: tools/mutate_c.py, deliberate bugs in core/src,
# one at a time, in build/mutate-c, against the core's ctest.
MUTATE_PY_DIR := build/mutate
MUTATE_JOBS ?= 2
# The Python run checks a stratified random sample of the mutants (tools/mutmut_run.py
# sample: this share of every module's, seeded): all 16,957 take over ten core-hours here.
# MUTATE_SAMPLE=1 checks every one.
MUTATE_SAMPLE ?= 0.1
MUTATE_SEED ?= 1
.PHONY: mutate mutate-py mutate-c
mutate: mutate-py mutate-c

mutate-py: install
	$(PIP) install -q --disable-pip-version-check $$($(PY) tools/requirements.py mutate)
	rm -rf $(MUTATE_PY_DIR) && mkdir -p $(MUTATE_PY_DIR)
	cp -r src tests pyproject.toml lcmtypes foxglove tools docs Makefile $(MUTATE_PY_DIR)/
	find $(MUTATE_PY_DIR) -name __pycache__ -prune -exec rm -rf {} +
	cp "$$($(PY) -c 'import botlab._core as c; print(c.__file__)')" $(MUTATE_PY_DIR)/src/botlab/
	cd $(MUTATE_PY_DIR) && $(abspath $(PY)) $(abspath tools/mutmut_run.py) sample --fraction $(MUTATE_SAMPLE) \
	  --seed $(MUTATE_SEED) --max-children $(MUTATE_JOBS) \
	  > mutmut-run.log 2>&1 || { tr '\r' '\n' < mutmut-run.log | tail -40; exit 1; }
	@cd $(MUTATE_PY_DIR) && $(abspath $(PY)) $(abspath tools/mutmut_run.py) score --sample --survivors

mutate-c: system-deps test-deps
	$(PYTHON) tools/mutate_c.py --work build/mutate-c --jobs $(MUTATE_JOBS)
