/* SPDX-License-Identifier: MIT */
/*
 * Runs an ATmega328P replay firmware (avr_replay.c) in simavr (libsimavr, cycle-exact) and turns
 * what it signals into text:
 *   GPIOR0  1 before an update, 2 after it: the cycles between the two writes, minus those of
 *           the firmware's first, empty bracket (the cost of the writes themselves);
 *   GPIOR1  a byte stream: the end of its static data (__heap_start, 2 bytes little-endian),
 *           then one record per update: w x y z (4 bytes each, float bits or Q2.30) and the
 *           filter's flags (2 bytes);
 *   cli + sleep ends the run (simavr stops, "cpu_Done").
 * Free RAM is painted before the reset vector runs; the lowest byte found changed at the end
 * gives the peak stack.
 *
 * Output: "q IMPL MODE TRACE STEP w x y z flags" per record (bench/check/trace_check.h's
 * format) and one "# cycles ..." and one "# stack ..." line.
 * usage: simavr_run MCU FIRMWARE.elf IMPL MODE TRACE   (MCU: atmega328p, or a larger part of the
 *        same core for a firmware that does not fit: atmega1284p)
 */
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <simavr/sim_avr.h>
#include <simavr/sim_elf.h>
#include <simavr/sim_io.h>

#define F_CPU_HZ     16000000u
#define GPIOR0_ADDR  0x3e /* data-space addresses (ATmega328P datasheet, 30. Register Summary) */
#define GPIOR1_ADDR  0x4a
#define RAM_START    0x100
#define PAINT        0xa5u
#define MAX_CYCLES   4000000000ull
#define MAX_UPDATES  4096u
#define RECORD_BYTES 18u
#define OUT_MAX      (2u + MAX_UPDATES * RECORD_BYTES)

typedef struct {
    avr_cycle_count_t start;
    int open;
    unsigned n;
    uint64_t cycles[MAX_UPDATES];
    uint8_t out[OUT_MAX];
    size_t out_len;
    int overflow;
} run_state;

static run_state rs;

static void on_mark(avr_t *avr, avr_io_addr_t addr, uint8_t v, void *param)
{
    (void)addr;
    (void)param;
    if (v == 1u && !rs.open) {
        rs.start = avr->cycle;
        rs.open = 1;
    } else if (v == 2u && rs.open) {
        if (rs.n < MAX_UPDATES) {
            rs.cycles[rs.n++] = avr->cycle - rs.start;
        } else {
            rs.overflow = 1;
        }
        rs.open = 0;
    }
}

static void on_byte(avr_t *avr, avr_io_addr_t addr, uint8_t v, void *param)
{
    (void)avr;
    (void)addr;
    (void)param;
    if (rs.out_len < OUT_MAX) {
        rs.out[rs.out_len++] = v;
    } else {
        rs.overflow = 1;
    }
}

static uint32_t le32(const uint8_t *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

static int cmp_i64(const void *a, const void *b)
{
    int64_t x = *(const int64_t *)a, y = *(const int64_t *)b;
    return x < y ? -1 : x > y;
}

int main(int argc, char **argv)
{
    if (argc != 6) {
        fprintf(stderr, "usage: simavr_run MCU FIRMWARE.elf IMPL MODE TRACE\n");
        return 2;
    }
    const char *mcu = argv[1];
    argv++;
    elf_firmware_t fw;
    memset(&fw, 0, sizeof fw);
    if (elf_read_firmware(argv[1], &fw) != 0) {
        fprintf(stderr, "simavr_run: %s: not an AVR ELF firmware\n", argv[1]);
        return 1;
    }
    avr_t *avr = avr_make_mcu_by_name(mcu);
    if (avr == NULL || avr_init(avr) != 0) {
        fprintf(stderr, "simavr_run: simavr has no %s\n", mcu);
        return 1;
    }
    avr->frequency = F_CPU_HZ;
    avr->log = LOG_ERROR; /* (simavr prints its "Loaded ..." lines regardless) */
    avr_load_firmware(avr, &fw);
    avr->frequency = F_CPU_HZ; /* the ELF carries no .mmcu section */
    memset(avr->data + RAM_START, PAINT, (size_t)avr->ramend + 1u - RAM_START);
    avr_register_io_write(avr, GPIOR0_ADDR, on_mark, NULL);
    avr_register_io_write(avr, GPIOR1_ADDR, on_byte, NULL);

    int state = cpu_Running;
    while (state != cpu_Done && state != cpu_Crashed && avr->cycle < MAX_CYCLES) {
        state = avr_run(avr);
    }
    if (state != cpu_Done) {
        fprintf(stderr, "simavr_run: %s: %s after %" PRIu64 " cycles\n", argv[1],
                state == cpu_Crashed ? "crashed" : "did not finish", (uint64_t)avr->cycle);
        return 1;
    }
    if (rs.overflow || rs.n < 1u || rs.out_len < 2u ||
        (rs.out_len - 2u) % RECORD_BYTES != 0u || (rs.out_len - 2u) / RECORD_BYTES != rs.n - 1u) {
        fprintf(stderr, "simavr_run: %s: %u brackets and %zu output bytes do not match\n",
                argv[1], rs.n, rs.out_len);
        return 1;
    }
    unsigned heap_start = (unsigned)rs.out[0] | (unsigned)rs.out[1] << 8;
    unsigned low = heap_start;
    while (low <= avr->ramend && avr->data[low] == PAINT) {
        low++;
    }
    unsigned updates = rs.n - 1u;
    for (unsigned i = 0; i < updates; i++) {
        const uint8_t *r = rs.out + 2u + (size_t)i * RECORD_BYTES;
        printf("q %s %s %s %u %08" PRIx32 " %08" PRIx32 " %08" PRIx32 " %08" PRIx32 " %u\n",
               argv[2], argv[3], argv[4], i, le32(r), le32(r + 4), le32(r + 8), le32(r + 12),
               (unsigned)r[16] | (unsigned)r[17] << 8);
    }
    /* Every bracket minus the empty one (within a cycle or two of what the writes cost in the
     * loop, where the compiler may keep the values in registers); the first update (the
     * filter's initialisation from the first sample) apart from the steady ones. */
    int64_t base = (int64_t)rs.cycles[0], sum = 0;
    static int64_t steady[MAX_UPDATES];
    unsigned ns = 0;
    for (unsigned i = 2; i < rs.n; i++) {
        steady[ns] = (int64_t)rs.cycles[i] - base;
        sum += steady[ns++];
    }
    qsort(steady, ns, sizeof steady[0], cmp_i64);
    printf("# cycles first %" PRId64 " steady n %u min %" PRId64 " median %" PRId64
           " mean %.1f max %" PRId64 " f_cpu %u\n",
           updates > 0u ? (int64_t)rs.cycles[1] - base : 0, ns, ns ? steady[0] : 0,
           ns ? steady[ns / 2u] : 0, ns ? (double)sum / ns : 0.0, ns ? steady[ns - 1u] : 0,
           F_CPU_HZ);
    printf("# stack peak %u bytes (static data ends at 0x%04x, RAM at 0x%04x)\n",
           (unsigned)avr->ramend + 1u - low, heap_start, (unsigned)avr->ramend);
    return 0;
}
