# relaytune firmware: a portable C99 core (core/) and two boards (boards/host, boards/avr328p).
#
#   make test        build and run the core's unit tests on this machine (needs cc)
#   make host-lib    the core as a shared library for the emulator (relaytune emulate)
#   make avr         the ATmega328P firmware (needs gcc-avr, avr-libc); prints its sizes
#   make flash PORT=/dev/ttyACM0   write it with avrdude (Optiboot at 115200; FLASH_BAUD=57600
#                                  for an old Nano bootloader)
#   make clean
#
# BUILD_DIR moves every output (the emulator builds into a cache of its own);
# EXTRA_CFLAGS adds flags, e.g. EXTRA_CFLAGS=-DRT_PROTOCOL_VERSION=2 for a test build.

BUILD_DIR ?= build
EXTRA_CFLAGS ?=
CC ?= cc
AVR_CC ?= avr-gcc
AVR_OBJCOPY ?= avr-objcopy
AVR_SIZE ?= avr-size
AVRDUDE ?= avrdude
PORT ?= /dev/ttyACM0
FLASH_BAUD ?= 115200
F_CPU ?= 16000000UL

CORE_SRC := core/rt_frame.c core/rt_core.c core/rt_control.c
CORE_HDR := core/rt_frame.h core/rt_wire.h core/rt_core.h core/rt_internal.h
WARN := -std=c99 -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Werror
HOST_CFLAGS := $(WARN) -O2 -fPIC -Icore -DRT_HISTORY=4096u $(EXTRA_CFLAGS)
AVR_CFLAGS := $(WARN) -Os -mmcu=atmega328p -DF_CPU=$(F_CPU) -Icore \
	-ffunction-sections -fdata-sections $(EXTRA_CFLAGS)

HOST_DIR := $(BUILD_DIR)/host
AVR_DIR := $(BUILD_DIR)/avr328p
HOST_LIB := $(HOST_DIR)/librelaytune_fw.so
TEST_BIN := $(HOST_DIR)/rt_tests
AVR_ELF := $(AVR_DIR)/relaytune-avr328p.elf
AVR_SIM_ELF := $(AVR_DIR)/relaytune-avr328p-sim.elf
AVR_HEX := $(AVR_DIR)/relaytune-avr328p.hex
VECTORS := tests/protocol_vectors.txt

.PHONY: test host-lib avr flash clean

test: $(TEST_BIN)
	$(TEST_BIN) $(VECTORS)

host-lib: $(HOST_LIB)

$(HOST_LIB): $(CORE_SRC) $(CORE_HDR) boards/host/rt_host.c
	@mkdir -p $(HOST_DIR)
	$(CC) $(HOST_CFLAGS) -shared -o $@ $(CORE_SRC) boards/host/rt_host.c

$(TEST_BIN): $(CORE_SRC) $(CORE_HDR) tests/rt_test.h tests/test_frame.c tests/test_core.c tests/run_tests.c -lm
	@mkdir -p $(HOST_DIR)
	$(CC) $(HOST_CFLAGS) -Itests -o $@ $(CORE_SRC) tests/test_frame.c tests/test_core.c tests/run_tests.c -lm

avr: $(AVR_HEX) $(AVR_SIM_ELF)
	$(AVR_SIZE) -C --mcu=atmega328p $(AVR_ELF)

AVR_OBJ := $(patsubst %.c,$(AVR_DIR)/%.o,$(CORE_SRC) boards/avr328p/main.c)

$(AVR_DIR)/%.o: %.c $(CORE_HDR)
	@mkdir -p $(dir $@)
	$(AVR_CC) $(AVR_CFLAGS) -c -o $@ $<

$(AVR_ELF): $(AVR_OBJ)
	$(AVR_CC) -mmcu=atmega328p -Wl,--gc-sections -o $@ $(AVR_OBJ)

# the same objects plus simavr's metadata section, linked outside flash and RAM
$(AVR_SIM_ELF): $(AVR_OBJ) $(AVR_DIR)/boards/avr328p/simavr_meta.o
	$(AVR_CC) -mmcu=atmega328p -Wl,--gc-sections -Wl,--section-start=.mmcu=0x910000 -Wl,--undefined=rt_mmcu_name \
		-o $@ $(AVR_OBJ) $(AVR_DIR)/boards/avr328p/simavr_meta.o

$(AVR_HEX): $(AVR_ELF)
	$(AVR_OBJCOPY) -O ihex -j .text -j .data $< $@

flash: $(AVR_HEX)
	$(AVRDUDE) -p m328p -c arduino -P $(PORT) -b $(FLASH_BAUD) -U flash:w:$(AVR_HEX):i

clean:
	rm -rf $(BUILD_DIR)
