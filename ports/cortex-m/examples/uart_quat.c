/* SPDX-License-Identifier: MIT */
/*
 * Example firmware: the fixed-point filter on a synthetic sensor, its orientation printed over
 * the UART in the wire protocol's line mode (qimu_wire_line_orientation, docs/wire-protocol.md),
 * e.g. "w:0.968912 x:0.000000 y:0.000000 z:0.247404 flags:0".
 *
 * The sensor lies level (the accelerometer reads +1 g on z) and turns about z at 0.5 rad/s,
 * sampled at 100 Hz; a line is printed every 25 samples (0.25 s), so after t seconds the filter
 * should report a rotation of 0.5 t rad about z: q = (cos(t/4), 0, 0, sin(t/4)).
 * Builds for mps2-an386 (uart_cmsdk.c) and microbit (uart_nrf51.c). Runs under qemu with
 * `-serial file:OUT` (or stdio); the end is signalled through semihosting so that qemu exits.
 *
 * The filter's configuration is the constant uart_quat_config.h, the default configuration at
 * RATE_HZ converted on the host by `qimu config --q30` (make config-headers), so that the
 * firmware has no floating point at all: on the Cortex-M0+ it links no soft-float helper
 * (make test-m0-float-free).
 */
#include <stdint.h>

#include "qimu/cf_q30.h"
#include "qimu/wire.h"
#include "semihost.h"
#include "uart.h"
#include "uart_quat_config.h"

#define RATE_HZ     100 /* the sample rate of uart_quat_config.h */
#define SAMPLES     100
#define PRINT_EVERY 25
#define BAUD        115200u
/* 0.5 rad/s in Q7.25: 0.5 * 2^25. */
#define GYRO_Z_Q25 16777216
/* 9.80665 m/s^2 (1 g) in Q16.16: round(9.80665 * 65536). */
#define ACCEL_Z_Q16 642689

static qimu_cf_q30 filter;

/* The filter's flags as the wire protocol names them (the ones this example can raise). */
static uint16_t wire_flags(uint16_t f)
{
    uint16_t w = 0u;
    w |= (f & QIMU_CF_FLAG_INITIALIZING) != 0u ? QIMU_WIRE_OFLAG_INITIALISING : 0u;
    w |= (f & QIMU_CF_FLAG_ACCEL_REJECTED) != 0u ? QIMU_WIRE_OFLAG_ACCEL_REJECTED : 0u;
    w |= (f & QIMU_CF_FLAG_AT_REST) != 0u ? QIMU_WIRE_OFLAG_REST : 0u;
    return w;
}

int main(void)
{
    if (uart_init(BAUD) != 0) {
        return 1;
    }
    if (qimu_cf_init_q30(&filter, &uart_quat_config) != QIMU_CF_OK) {
        uart_puts("configuration refused\r\n");
        return 1;
    }
    const qimu_vec3_i32 gyro = {0, 0, GYRO_Z_Q25};
    const qimu_vec3_i32 accel = {0, 0, ACCEL_Z_Q16};
    for (int i = 1; i <= SAMPLES; i++) {
        qimu_cf_update_q30(&filter, &gyro, &accel, NULL);
        if (i % PRINT_EVERY == 0) {
            qimu_wire_orientation m;
            char line[QIMU_WIRE_LINE_MAX];
            m.q = qimu_cf_quat_q30(&filter);
            m.flags = wire_flags(qimu_cf_flags_q30(&filter));
            uart_write(line, qimu_wire_line_orientation(&m, line, sizeof line));
        }
    }
    return 0;
}
