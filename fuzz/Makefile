# Fuzz harnesses (fuzz/README.md).  Called from the top Makefile:
#   make fuzz FUZZ_SECONDS=N   each harness for N seconds
#   make fuzz-smoke            (part of make test) the findings and seeds, then 2 s each
# Binaries, the growing corpus and crash artifacts go to build/fuzz, never
# into the checked-in seed corpus fuzz/corpus/<harness>.

SHELL := /bin/bash
.SHELLFLAGS := -o pipefail -c
ROOT := ..
BUILD := $(ROOT)/build/fuzz
FUZZ_SECONDS ?= 60
PYTHON ?= python3
CC := clang
SANITIZE := -fsanitize=address,undefined -fno-sanitize-recover=all
CFLAGS := -std=c11 -g -O1 -fno-omit-frame-pointer -I$(ROOT)/core/include $(SANITIZE)
# Project flags; -Wdouble-promotion and -fno-math-errno as core's own build.
WARN := -Wall -Wextra -Wpedantic -Wdouble-promotion -Werror -fno-math-errno

C_HARNESSES := drive odometry gyro path_follower mbot_frame
PY_HARNESSES := profile calibration maze
CORE_SOURCES := $(wildcard $(ROOT)/core/src/*.c)
CORE_HEADERS := $(wildcard $(ROOT)/core/include/botlab/*.h $(ROOT)/core/src/*.h)
CORE_OBJECTS := $(patsubst $(ROOT)/core/src/%.c,$(BUILD)/core/%.o,$(CORE_SOURCES))

# The line make fuzz reports is libFuzzer's own "Done N runs in S second(s)";
# -print_final_stats adds the coverage and corpus figures.  Findings (fuzz/
# findings/<harness>-*) are replayed first: a fixed crash must stay fixed.
# -max_len for the loaders: a profile is 4 KB, and Python refuses ints of
# over 4300 digits.
# CORPUS_OUT: where libFuzzer adds inputs (the smoke uses a fresh one, so its
# time does not grow with the corpus of earlier long runs).
CORPUS_OUT ?= $(BUILD)/corpus
FUZZ_FLAGS = -max_total_time=$(FUZZ_SECONDS) -print_final_stats=1 -timeout=10 -rss_limit_mb=1024 \
  -artifact_prefix=$(BUILD)/artifacts/$*- $(CORPUS_OUT)/$* corpus/$*

# Progress lines and the recommended dictionary: thousands of lines in a long run.
QUIET := ^(\#[0-9]+\s+(NEW|REDUCE|pulse)|\s+NEW_FUNC|\".*\" \# Uses)

# Each target replays its findings, then fuzzes even when a replay failed (a
# known open bug must not hide new ones), and fails if either did.
.PHONY: run build $(addprefix run-,$(C_HARNESSES) $(PY_HARNESSES))
run: $(addprefix run-,$(C_HARNESSES) $(PY_HARNESSES))
build: $(addprefix $(BUILD)/fuzz_,$(C_HARNESSES))

$(BUILD)/core/%.o: $(ROOT)/core/src/%.c $(CORE_HEADERS)
	@mkdir -p $(@D)
	@echo "  CC $(notdir $<)"
	@$(CC) $(CFLAGS) $(WARN) -fsanitize=fuzzer-no-link -c $< -o $@

$(BUILD)/fuzz_%: fuzz_%.c fuzz_input.h $(CORE_HEADERS) $(CORE_OBJECTS)
	@echo "  CCLD $(notdir $@)"
	@$(CC) $(CFLAGS) $(WARN) -fsanitize=fuzzer $< $(CORE_OBJECTS) -lm -o $@

.SECONDARY: $(CORE_OBJECTS)

findings = $(wildcard findings/$(1)-*)

$(addprefix run-,$(C_HARNESSES)): run-%: $(BUILD)/fuzz_%
	@mkdir -p $(CORPUS_OUT)/$* $(BUILD)/artifacts
	@echo "== fuzz $* ($(FUZZ_SECONDS) s, libFuzzer)"
	@status=0; \
	$(if $(call findings,$*),$(BUILD)/fuzz_$* $(call findings,$*) || status=1;) \
	$(BUILD)/fuzz_$* $(FUZZ_FLAGS) 2>&1 | grep -vE "$(QUIET)" || status=1; \
	exit $$status

$(addprefix run-,$(PY_HARNESSES)): run-%:
	@mkdir -p $(CORPUS_OUT)/$* $(BUILD)/artifacts
	@echo "== fuzz $* ($(FUZZ_SECONDS) s, atheris)"
	@status=0; \
	$(if $(call findings,$*),$(PYTHON) fuzz_loaders.py $* $(call findings,$*) || status=1;) \
	$(PYTHON) fuzz_loaders.py $* $(FUZZ_FLAGS) -max_len=8192 2>&1 | grep -vE "$(QUIET)" || status=1; \
	exit $$status
