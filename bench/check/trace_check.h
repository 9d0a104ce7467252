/* SPDX-License-Identifier: MIT */
/**
 * @file trace_check.h
 * @brief On-target correctness: the first samples of recorded traces (converted at build time
 *        by trace_to_c.py) through qimu-f32 and qimu-q30, 6D and 9D, exactly as qimu-replay
 *        runs them. The same code is built for the host and for each target; the driver
 *        (trace_check.py) compares the printouts.
 */
#ifndef QIMU_BENCH_TRACE_CHECK_H
#define QIMU_BENCH_TRACE_CHECK_H

#include <stdint.h>

#include "qimu/conventions.h"

/** One trace row as qimu-replay hands it to the filter (float SI units). */
typedef struct {
    float gyro_rad_s[3];
    float accel_m_s2[3];
    float mag_ut[3];
    float dt_s;      /**< t - t_previous (0 for the first row, which uses the nominal rate) */
    uint8_t has_mag; /**< the row has a magnetometer sample */
} trace_check_sample;

typedef struct {
    const char *name; /**< NULL ends the table */
    float rate_hz;
    float gyro_range_rad_s; /**< 0: the header has none (the filter default is kept) */
    qimu_earth_frame earth_frame;
    uint32_t n;
    const trace_check_sample *samples;
} trace_check_trace;

/** Where the generated sample arrays live: nothing (const data) unless the build says otherwise,
 *  as the ATmega328P replay (ports/arduino/sim) does with PROGMEM, since const data in RAM
 *  would not fit there. */
#ifndef TRACE_CHECK_ROM
#define TRACE_CHECK_ROM
#endif

/** Generated (build/.../trace_data.c). */
extern const trace_check_trace trace_check_traces[];

/** Provided by the program: write one NUL-terminated line (it ends with '\n'). */
void trace_check_out(const char *line);

/**
 * @brief Run every trace through every filter; one line per step:
 *        "q IMPL MODE TRACE STEP w x y z flags" (hex words: float bits or Q2.30), then
 *        "end". A configuration the filter refuses prints "error ...".
 * @return 0, or 1 when a configuration was refused
 */
int trace_check_run(void);

#endif /* QIMU_BENCH_TRACE_CHECK_H */
