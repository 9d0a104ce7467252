/* SPDX-License-Identifier: MIT */
/* An I2C bus segment with one emulated part, fault injection and counters (see emu_bus.h). */
#include "emu_bus.h"

#include "akm_regs.h"
#include <errno.h>
#include <inttypes.h>
#include <stdlib.h>
#include <string.h>

static const char *const fault_names[EMU_FAULT_KINDS] = {
    "nack", "eio", "timeout", "again", "short", "drdy_low", "drdy_high", "vanish",
};

const char *emu_fault_name(emu_fault_kind k)
{
    return (unsigned)k < EMU_FAULT_KINDS ? fault_names[k] : "?";
}

void emu_bus_init(emu_bus *b, emu_imu *dev, uint8_t addr)
{
    memset(b, 0, sizeof *b);
    b->dev = dev;
    b->addr = addr;
    /* The magnetometer inside a 9-axis part answers at its auxiliary-bus address when the
     * part's pass-through is open (emu_imu_mag_visible()). */
    b->mag_addr = dev->ak.type != EMU_AK_NONE ? AKM_I2C_ADDR : 0u;
}

static int parse_u64(const char **p, uint64_t *out)
{
    char *end;
    unsigned long long v;
    if (**p < '0' || **p > '9') {
        return -1;
    }
    errno = 0;
    v = strtoull(*p, &end, 10);
    if (errno != 0) {
        return -1;
    }
    *p = end;
    *out = v;
    return 0;
}

int emu_bus_add_faults(emu_bus *b, const char *spec, char *err, size_t err_len)
{
    const char *p = spec;

    while (p != NULL && *p != '\0') {
        emu_fault f = {EMU_FAULT_KINDS, 0, 1, 0};
        size_t len = strcspn(p, "@");
        unsigned k;
        const char *item = p;

        for (k = 0; k < EMU_FAULT_KINDS; k++) {
            if (strlen(fault_names[k]) == len && strncmp(p, fault_names[k], len) == 0) {
                f.kind = (emu_fault_kind)k;
            }
        }
        if (f.kind == EMU_FAULT_KINDS || p[len] != '@') {
            snprintf(err, err_len,
                     "fault '%.*s': want KIND@START[xCOUNT][/EVERY], KIND one of "
                     "nack eio timeout again short drdy_low drdy_high vanish",
                     (int)strcspn(item, ","), item);
            return -1;
        }
        p += len + 1;
        if (parse_u64(&p, &f.start) != 0 || f.start == 0 ||
            (*p == 'x' && (++p, parse_u64(&p, &f.count) != 0 || f.count == 0)) ||
            (*p == '/' && (++p, parse_u64(&p, &f.every) != 0 || f.every < f.count)) ||
            (*p != ',' && *p != '\0')) {
            snprintf(err, err_len, "fault '%.*s': START >= 1, COUNT >= 1, EVERY >= COUNT",
                     (int)strcspn(item, ","), item);
            return -1;
        }
        if (b->n_faults == EMU_MAX_FAULTS) {
            snprintf(err, err_len, "more than %d faults", EMU_MAX_FAULTS);
            return -1;
        }
        b->faults[b->n_faults++] = f;
        if (*p == ',') {
            p++;
        }
    }
    return 0;
}

static int active(const emu_bus *b, emu_fault_kind kind, uint64_t t)
{
    size_t i;
    for (i = 0; i < b->n_faults; i++) {
        const emu_fault *f = &b->faults[i];
        if (f->kind != kind || t < f->start) {
            continue;
        }
        if (f->every > 0 ? (t - f->start) % f->every < f->count : t - f->start < f->count) {
            return 1;
        }
    }
    return 0;
}

static int fail(emu_bus *b, int err)
{
    b->n.failed++;
    return err;
}

int emu_bus_transfer(emu_bus *b, double now_s, emu_msg *msgs, size_t n)
{
    uint64_t t = ++b->n.transfers, status_reads;
    size_t i, short_msg = n;
    int rc = 0;

    for (i = 0; i < n; i++) {
        msgs[i].done = 0;
    }
    if (active(b, EMU_FAULT_VANISH, t)) {
        if (!b->vanished) {
            b->vanished = 1;
            b->n.vanish_episodes++;
        }
        b->n.injected[EMU_FAULT_VANISH]++;
        return fail(b, -ENXIO);
    }
    if (b->vanished) {
        /* Back, as after a power cycle. */
        b->vanished = 0;
        b->n.returns++;
        b->dev->now_s = now_s;
        emu_imu_reset(b->dev);
    }
    for (i = 0; i < n; i++) {
        if (msgs[i].addr != b->addr &&
            (b->mag_addr == 0 || msgs[i].addr != b->mag_addr || !emu_imu_mag_visible(b->dev))) {
            b->n.wrong_addr++;
            return fail(b, -ENXIO);
        }
    }
    if (b->end_mode == EMU_END_NACK && b->dev->src_ended) {
        b->n.end_nacks++;
        return fail(b, -ENXIO);
    }
    if (active(b, EMU_FAULT_NACK, t)) {
        b->n.injected[EMU_FAULT_NACK]++;
        return fail(b, -ENXIO);
    }
    if (active(b, EMU_FAULT_EIO, t)) {
        b->n.injected[EMU_FAULT_EIO]++;
        return fail(b, -EIO);
    }
    if (active(b, EMU_FAULT_TIMEOUT, t)) {
        b->n.injected[EMU_FAULT_TIMEOUT]++;
        return fail(b, -ETIMEDOUT);
    }
    if (active(b, EMU_FAULT_AGAIN, t)) {
        b->n.injected[EMU_FAULT_AGAIN]++;
        return fail(b, -EAGAIN);
    }
    if (active(b, EMU_FAULT_SHORT, t)) {
        for (i = 0; i < n; i++) {
            if (msgs[i].read && msgs[i].len >= 2) {
                short_msg = i;
            }
        }
        if (short_msg < n) {
            b->n.injected[EMU_FAULT_SHORT]++;
        }
    }
    b->dev->drdy_force = -1;
    if (active(b, EMU_FAULT_DRDY_LOW, t)) {
        b->dev->drdy_force = 0;
    } else if (active(b, EMU_FAULT_DRDY_HIGH, t)) {
        b->dev->drdy_force = 1;
    }
    status_reads = b->dev->n.status_reads;
    /* In lockstep only the IMU's own transfers move it on, so that reading the LIS3MDL beside
     * it right after the IMU's outputs still sees the same sample. */
    for (i = 0; i < n && b->dev->time_mode == EMU_TIME_LOCKSTEP && msgs[i].addr != b->addr; i++) {
    }
    if (i < n || n == 0 || b->dev->time_mode != EMU_TIME_LOCKSTEP) {
        emu_imu_advance(b->dev, now_s);
    } else {
        b->dev->now_s = now_s;
    }
    for (i = 0; i < n; i++) {
        size_t len = i == short_msg ? msgs[i].len / 2 : msgs[i].len;
        int mag = b->mag_addr != 0 && msgs[i].addr == b->mag_addr;
        if (msgs[i].read) {
            (mag ? emu_imu_mag_read : emu_imu_read)(b->dev, msgs[i].buf, len);
            b->n.bytes_read += len;
        } else {
            (mag ? emu_imu_mag_write : emu_imu_write)(b->dev, msgs[i].buf, len);
            b->n.bytes_written += len;
        }
        msgs[i].done = len;
        if (i == short_msg) {
            rc = 1;
            b->n.shorted++;
            break;
        }
    }
    if (b->dev->drdy_force >= 0) {
        /* Counted per status read the stuck line changed. */
        b->n.injected[b->dev->drdy_force ? EMU_FAULT_DRDY_HIGH : EMU_FAULT_DRDY_LOW] +=
            b->dev->n.status_reads - status_reads;
    }
    b->dev->drdy_force = -1;
    return rc;
}

/* ------------------------------------------------------------------------------------------ */
/* qimu_bus adapter (in-process driver tests)                                                 */

static int to_qimu(int rc)
{
    switch (rc) {
    case 0:
        return QIMU_SENSOR_OK;
    case 1:
        return QIMU_BUS_ERR_SHORT;
    case -ENXIO:
        return QIMU_BUS_ERR_NACK;
    case -ETIMEDOUT:
        return QIMU_BUS_ERR_TIMEOUT;
    default:
        return QIMU_BUS_ERR_IO;
    }
}

static int q_read(void *ctx, uint8_t addr, uint8_t reg, uint8_t *buf, size_t len)
{
    emu_bus *b = ctx;
    emu_msg m[2] = {{addr, 0, &reg, 1, 0}, {addr, 1, buf, len, 0}};
    return to_qimu(emu_bus_transfer(b, b->sim_now_s, m, 2));
}

static int q_write(void *ctx, uint8_t addr, uint8_t reg, uint8_t value)
{
    emu_bus *b = ctx;
    uint8_t d[2] = {reg, value};
    emu_msg m = {addr, 0, d, 2, 0};
    return to_qimu(emu_bus_transfer(b, b->sim_now_s, &m, 1));
}

static void q_delay(void *ctx, uint32_t us)
{
    emu_bus *b = ctx;
    b->sim_now_s += (double)us * 1e-6;
}

void emu_bus_as_qimu(emu_bus *b, qimu_bus *out)
{
    out->read_regs = q_read;
    out->write_reg = q_write;
    out->delay_us = q_delay;
    out->ctx = b;
}

void emu_bus_dump(const emu_bus *b, FILE *f)
{
    unsigned k;
    const emu_imu_counters *d = &b->dev->n;

    fprintf(f, "transfers=%" PRIu64 "\nfailed=%" PRIu64 "\nshorted=%" PRIu64 "\n", b->n.transfers,
            b->n.failed, b->n.shorted);
    for (k = 0; k < EMU_FAULT_KINDS; k++) {
        fprintf(f, "injected_%s=%" PRIu64 "\n", fault_names[k], b->n.injected[k]);
    }
    fprintf(f,
            "wrong_addr=%" PRIu64 "\nvanish_episodes=%" PRIu64 "\nreturns=%" PRIu64
            "\nend_nacks=%" PRIu64 "\nbytes_read=%" PRIu64 "\nbytes_written=%" PRIu64 "\n",
            b->n.wrong_addr, b->n.vanish_episodes, b->n.returns, b->n.end_nacks, b->n.bytes_read,
            b->n.bytes_written);
    fprintf(f,
            "samples_produced=%" PRIu64 "\nsamples_consumed=%" PRIu64
            "\nsamples_overwritten=%" PRIu64 "\nfifo_pushed=%" PRIu64 "\nfifo_dropped=%" PRIu64
            "\nstatus_reads=%" PRIu64 "\ndrdy_seen=%" PRIu64 "\nint_pulses=%" PRIu64
            "\nresets=%" PRIu64 "\nwhoami_reads=%" PRIu64 "\nsource_ended=%d\n",
            d->produced, d->consumed, d->overwritten, d->fifo_pushed, d->fifo_dropped,
            d->status_reads, d->drdy_seen, d->int_pulses, d->resets, d->whoami_reads,
            b->dev->src_ended);
}
