/* Metadata for the simavr test build only (no code): an ".mmcu" ELF section that tells
 * simavr's command-line tool the MCU, its clock and which registers to write to a VCD file.
 *
 * simavr (Debian package simavr) reads this section from the ELF; its layout is a list of
 * (tag, length, value) records, parsed by simavr's sim/sim_elf.c. The section is linked at
 * 0x910000, outside flash and RAM, so the code of the simulated ELF is byte for byte the
 * code of the flashed one (tests/hardware/test_simavr.py compares them).
 *
 * Traced: UDR0 (every byte the firmware transmits), OCR0A (the PWM output code) and TCCR0A
 * (whose COM0A1 bit connects the PWM to pin D6).
 */
#include <avr/io.h>
#include <stdint.h>

#define MMCU __attribute__((section(".mmcu"), used))

/* tag numbers of simavr's mmcu section format */
enum { TAG_NAME = 1, TAG_FREQUENCY = 2, TAG_VCD_FILENAME = 12, TAG_VCD_PERIOD = 13,
       TAG_VCD_TRACE = 14 };

struct mmcu_long { uint8_t tag, len; uint32_t val; } __attribute__((packed));
struct mmcu_string { uint8_t tag, len; char text[64]; } __attribute__((packed));
struct mmcu_trace { uint8_t tag, len, mask; uint16_t addr; char name[32]; } __attribute__((packed));

const struct mmcu_string rt_mmcu_name MMCU = {TAG_NAME, 64, "atmega328p"};
const struct mmcu_long rt_mmcu_freq MMCU = {TAG_FREQUENCY, 4, F_CPU};
const struct mmcu_string rt_mmcu_vcd MMCU = {TAG_VCD_FILENAME, 64, "relaytune-uart.vcd"};
const struct mmcu_long rt_mmcu_period MMCU = {TAG_VCD_PERIOD, 4, 1000};
const struct mmcu_trace rt_mmcu_traces[3] MMCU = {
    {TAG_VCD_TRACE, 35, 0xFF, 0xC6, "UDR0"},
    {TAG_VCD_TRACE, 35, 0xFF, 0x47, "OCR0A"},
    {TAG_VCD_TRACE, 35, 0xFF, 0x44, "TCCR0A"},
};
