# Cross build of botlab's core for the RP2040's Cortex-M0+ (plain GNU make).
#
#   make -C firmware                  # -> build/firmware/botlab_firmware.elf
#   make -C firmware BUILD=/tmp/fw    # anywhere else
#   make -C firmware ROBOT=mbot-26 CALIBRATION=cal.toml   # another robot
#
# The image's config (botlab_config.h) is generated from the profile ROBOT (a
# shipped name or a TOML path; default mbot-105) and the calibration file
# CALIBRATION (optional) by botlab itself, through the same declarations
# as every other use of the profile: python -m botlab.robot.firmware_config
# (docs/firmware.md).  A relative path is relative to firmware/ here (the
# top-level `make firmware` makes paths absolute, relative to the top).  It
# runs on every make and rewrites the header only
# when its text changed, so a new ROBOT, CALIBRATION, profile or calibration
# rebuilds main.c, and nothing else does.
#
# Every core/src/*.c is compiled (wildcard: a new core module is picked up
# with no edit here) into libbotlab_core.a, which main.c + startup.c link
# against with newlib-nano.  The top-level `make firmware` installs the
# toolchain when it is missing and then runs this file.

FW_DIR := $(patsubst %/,%,$(dir $(abspath $(lastword $(MAKEFILE_LIST)))))
ROOT := $(abspath $(FW_DIR)/..)
BUILD ?= $(ROOT)/build/firmware
override BUILD := $(abspath $(BUILD))

ROBOT ?= mbot-105
CALIBRATION ?=
PYTHON ?= $(ROOT)/.venv/bin/python

CROSS ?= arm-none-eabi-
CC := $(CROSS)gcc
AR := $(CROSS)ar
SIZE := $(CROSS)size
OBJCOPY := $(CROSS)objcopy

CPU_FLAGS := -mcpu=cortex-m0plus -mthumb
# The core's own warning set (docs/core.md), plus what a bare-metal image
# needs: sections per function/object so --gc-sections drops what the loop
# never calls, and no errno from maths (the core checks isfinite itself).
CFLAGS := $(CPU_FLAGS) -Os -g -std=c11 -Wall -Wextra -Wpedantic -Wdouble-promotion -Werror \
          -ffunction-sections -fdata-sections -fno-math-errno
CPPFLAGS := -I$(ROOT)/core/include -MMD -MP
LDFLAGS := $(CPU_FLAGS) -nostartfiles --specs=nano.specs --specs=nosys.specs \
           -T $(FW_DIR)/rp2040.ld -Wl,--gc-sections -Wl,--fatal-warnings \
           -Wl,-Map=$(BUILD)/botlab_firmware.map
LDLIBS := -lm

CORE_SRC := $(sort $(wildcard $(ROOT)/core/src/*.c))
CORE_OBJ := $(patsubst $(ROOT)/core/src/%.c,$(BUILD)/core/%.o,$(CORE_SRC))
APP_SRC := $(FW_DIR)/main.c $(FW_DIR)/startup.c $(FW_DIR)/int64_to_float.c
APP_OBJ := $(patsubst $(FW_DIR)/%.c,$(BUILD)/app/%.o,$(APP_SRC))

CONFIG_H := $(BUILD)/generated/botlab_config.h

LIB := $(BUILD)/libbotlab_core.a
ELF := $(BUILD)/botlab_firmware.elf
BIN := $(BUILD)/botlab_firmware.bin

.PHONY: all board clean
all: $(ELF) $(BIN)

# --- the board image (firmware/board/: Rust glue + this core) ----------------
# Debian's rustc-web builds core for thumbv6m itself (-Z build-std, hence
# RUSTC_BOOTSTRAP=1: firmware/board/.cargo/config.toml); a rustup toolchain
# earlier on PATH must not shadow it, so both are named by path.  Every crate
# is pinned by firmware/board/Cargo.lock (--locked).  The config is generated
# for the board's main loop (--board: one control tick per 220 Hz pass).
CARGO ?= /usr/bin/cargo
RUSTC ?= /usr/bin/rustc
BOARD_BUILD := $(BUILD)/board
BOARD_CONFIG_H := $(BOARD_BUILD)/generated/botlab_config.h
BOARD_SRC := $(FW_DIR)/board/shim/board_shim.c
BOARD_OBJ := $(patsubst $(FW_DIR)/%.c,$(BOARD_BUILD)/obj/%.o,$(BOARD_SRC))
BOARD_LIB := $(BOARD_BUILD)/libbotlab_board.a
# The board's own copy of the core, at -O2: the pass's time is its budget
# (docs/firmware.md, "Budget": -O2 took 7 % off the worst pass for 6 KB of
# flash); the bench image keeps -Os, whose size its budgets measure.
BOARD_CFLAGS := $(filter-out -Os,$(CFLAGS)) -O2
# With the core, so that its int64 -> float conversions find botlab's float-only
# __aeabi_l2f / __aeabi_ul2f in the same archive, before libgcc's (which go
# through double: "Two things the cross build found").
BOARD_CORE_OBJ := $(patsubst $(ROOT)/core/src/%.c,$(BOARD_BUILD)/core/%.o,$(CORE_SRC)) \
  $(BOARD_BUILD)/core/int64_to_float.o
BOARD_CORE_LIB := $(BOARD_BUILD)/libbotlab_core.a
BOARD_ELF := $(BUILD)/botlab-mbot.elf
BOARD_UF2 := $(BUILD)/botlab-mbot.uf2
CARGO_TARGET := $(BOARD_BUILD)/cargo
# The commit the image reports (its status topic): "unknown" where there is no git;
# written beside the image too (commit.txt), for the tests to know what it took.
BOARD_COMMIT := $(or $(shell git -C $(ROOT) rev-parse --short=8 HEAD 2>/dev/null),unknown)
BOARD_VERSION := $(shell sed -n 's/^version = "\(.*\)"/\1/p' $(FW_DIR)/board/Cargo.toml | head -n 1)
# Beside the image, what it was built for: `botlab serve --firmware` serves the
# robot the image's config was generated from, and says its version.
BOARD_MANIFEST := $(BUILD)/botlab-mbot.json

board: $(BOARD_UF2)

# The BHI160B needs its vendor RAM patch and the vendor's driver, neither of which
# botlab has (docs/firmware.md, "The IMU"): a patch alone cannot be used.
ifneq ($(BHI160_PATCH),)
$(error BHI160_PATCH: the board image has no BHI160B driver, so it cannot use the IMU's RAM patch $(BHI160_PATCH); it runs without the IMU (docs/firmware.md, "The IMU"))
endif

$(BOARD_BUILD)/obj/%.o: $(FW_DIR)/%.c $(BOARD_CONFIG_H)
	@mkdir -p $(dir $@)
	$(CC) $(CPPFLAGS) -I$(BOARD_BUILD)/generated $(BOARD_CFLAGS) -c $< -o $@

$(BOARD_BUILD)/core/%.o: $(ROOT)/core/src/%.c
	@mkdir -p $(dir $@)
	$(CC) $(CPPFLAGS) $(BOARD_CFLAGS) -c $< -o $@

$(BOARD_BUILD)/core/int64_to_float.o: $(FW_DIR)/int64_to_float.c
	@mkdir -p $(dir $@)
	$(CC) $(CPPFLAGS) $(BOARD_CFLAGS) -c $< -o $@

$(BOARD_CORE_LIB): $(BOARD_CORE_OBJ) $(BUILD)/core/sources.txt
	rm -f $@
	$(AR) rcs $@ $(BOARD_CORE_OBJ)

$(BOARD_CONFIG_H): FORCE | $(BOARD_BUILD)/generated
	@command -v $(PYTHON) >/dev/null || { echo "firmware: $(PYTHON) not found: run make install" \
	  "(the image's config is generated by botlab), or pass PYTHON=..." >&2; exit 2; }
	$(PYTHON) -m botlab.robot.firmware_config --board --robot '$(ROBOT)' \
	  $(if $(CALIBRATION),--calibration '$(CALIBRATION)') --out $@

$(BOARD_LIB): $(BOARD_OBJ)
	rm -f $@
	$(AR) rcs $@ $(BOARD_OBJ)

# cargo decides itself what to rebuild (build.rs watches the two archives).
$(BOARD_ELF): $(BOARD_LIB) $(BOARD_CORE_LIB) FORCE
	cd $(FW_DIR)/board && RUSTC_BOOTSTRAP=1 RUSTC=$(RUSTC) CARGO_TARGET_DIR=$(CARGO_TARGET) \
	  BOTLAB_BOARD_LIB_DIR=$(BOARD_BUILD) BOTLAB_FW_COMMIT=$(BOARD_COMMIT) \
	  $(CARGO) build --release --locked --quiet
	@echo $(BOARD_COMMIT) > $(BOARD_BUILD)/commit.txt
	@printf '{"image": "botlab-mbot", "version": "%s", "commit": "%s", "robot": "%s", "calibration": "%s"}\n' \
	  '$(BOARD_VERSION)' '$(BOARD_COMMIT)' '$(ROBOT)' '$(notdir $(CALIBRATION))' > $(BOARD_MANIFEST).tmp
	@mv $(BOARD_MANIFEST).tmp $(BOARD_MANIFEST)
	@cmp -s $(CARGO_TARGET)/thumbv6m-none-eabi/release/botlab-mbot $@ || \
	  cp $(CARGO_TARGET)/thumbv6m-none-eabi/release/botlab-mbot $@
	$(SIZE) $@

$(BOARD_UF2): $(BOARD_ELF)
	$(PYTHON) -m botlab.firmware.uf2 $< $@

$(BOARD_BUILD)/generated:
	mkdir -p $@

$(BUILD)/core/%.o: $(ROOT)/core/src/%.c | $(BUILD)/core
	$(CC) $(CPPFLAGS) $(CFLAGS) -c $< -o $@

$(BUILD)/app/%.o: $(FW_DIR)/%.c | $(BUILD)/app
	$(CC) $(CPPFLAGS) -I$(BUILD)/generated $(CFLAGS) -c $< -o $@

# main.c includes the generated config (the first build needs it before
# the compiler's dependency file exists).
$(BUILD)/app/main.o: $(CONFIG_H)

$(CONFIG_H): FORCE | $(BUILD)/generated
	@command -v $(PYTHON) >/dev/null || { echo "firmware: $(PYTHON) not found: run make install" \
	  "(the image's config is generated by botlab), or pass PYTHON=..." >&2; exit 2; }
	$(PYTHON) -m botlab.robot.firmware_config --robot '$(ROBOT)' \
	  $(if $(CALIBRATION),--calibration '$(CALIBRATION)') --out $@

# Archived afresh each time, so a core module that was removed does not
# linger as a stale member.  The file list is a dependency too: adding or
# removing a core source relinks even when no object is newer.
$(LIB): $(CORE_OBJ) $(BUILD)/core/sources.txt
	rm -f $@
	$(AR) rcs $@ $(CORE_OBJ)

$(BUILD)/core/sources.txt: FORCE | $(BUILD)/core
	@echo "$(notdir $(CORE_SRC))" | cmp -s - $@ || echo "$(notdir $(CORE_SRC))" > $@

$(ELF): $(APP_OBJ) $(LIB) $(FW_DIR)/rp2040.ld
	$(CC) $(LDFLAGS) $(APP_OBJ) $(LIB) $(LDLIBS) -o $@
	$(SIZE) $@

# The flash image from 0x10000000 (boot2 slot, vectors, code, .data's
# initial values): what a programmer would write, and what the emulator loads.
$(BIN): $(ELF)
	$(OBJCOPY) -O binary $< $@

$(BUILD)/core $(BUILD)/app $(BUILD)/generated:
	mkdir -p $@

clean:
	rm -rf $(BUILD)

.PHONY: FORCE
FORCE:

-include $(CORE_OBJ:.o=.d) $(APP_OBJ:.o=.d) $(BOARD_CORE_OBJ:.o=.d) $(BOARD_OBJ:.o=.d)
