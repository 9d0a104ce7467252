/* SPDX-License-Identifier: MIT */
/*
 * i2cemu_client: drives a sensor through the real open/ioctl/read/write calls on /dev/i2c-N,
 * as a Linux program would, and checks what it saw against the counters the i2c-dev emulator
 * (libqimu_i2cemu.so, run under LD_PRELOAD) wrote. The test of the preload library
 * (tests/emu/run_i2cemu_tests.sh) runs it once per scenario.
 *
 * usage: i2cemu_client --bus N --addr A [--part NAME] --io rdwr|smbus|rw --samples N
 *                      [--trace FILE] [--counters FILE] [--lockstep] [--self-test]
 *                      [--until-gone] [--fifo] [--tol-lsb X] [--expect-stale] [--edges]
 *                      [--expect-mag] [--rate HZ (default 200)]
 * --edges first checks the error paths of the node (bad addresses, unknown ioctls, oversized
 * transfers, transfer types the adapter lacks) and that other files are untouched.
 * --expect-mag requires magnetometer samples (at least one per 8 samples), each matching the
 * trace's field.
 * --expect-stale requires more samples read than the part produced (a data-ready status stuck
 * high in real time: the same sample is read again; samples are not matched to rows then).
 * Each sample must equal a trace row within X LSB (default 0.5: the part's rounding; against
 * a QIMU_I2CEMU_SERVED trace the only error left is its 6 decimals). Without --part the part
 * is detected by WHO_AM_I. Exit 0 when every check holds, 1 with "FAIL:
 * ..." lines otherwise, 2 on bad usage. Recovery as a port would do it: 3 NACKs in a row or 50
 * polls without data re-probe and re-configure the part.
 */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <inttypes.h>
#include <linux/i2c-dev.h>
#include <linux/i2c.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <time.h>
#include <unistd.h>

#include "emu_trace.h"
#include "sensor.h"

typedef struct {
    int fd;
    int io;    /* 0 rdwr, 1 smbus, 2 read/write */
    int slave; /* address set with I2C_SLAVE (SMBus and read/write go to it) */
    uint64_t transfers, enxio, eio, etimedout, eagain, other, shorts;
} client_bus;

static int map_errno(client_bus *c, int err)
{
    switch (err) {
    case ENXIO:
    case EREMOTEIO:
        c->enxio++;
        return QIMU_BUS_ERR_NACK;
    case ETIMEDOUT:
        c->etimedout++;
        return QIMU_BUS_ERR_TIMEOUT;
    case EIO:
        c->eio++;
        return QIMU_BUS_ERR_IO;
    case EAGAIN:
        c->eagain++;
        return QIMU_BUS_ERR_IO;
    default:
        c->other++;
        fprintf(stderr, "i2cemu_client: unexpected errno %d (%s)\n", err, strerror(err));
        return QIMU_BUS_ERR_IO;
    }
}

/* SMBus and read()/write() go to the I2C_SLAVE address: switch when the driver talks to
 * another device (the LIS3MDL beside an LSM6DSOX). */
static int c_slave(client_bus *c, uint8_t addr)
{
    if (c->io != 0 && c->slave != addr) {
        if (ioctl(c->fd, I2C_SLAVE, addr) < 0) {
            return map_errno(c, errno);
        }
        c->slave = addr;
    }
    return QIMU_SENSOR_OK;
}

static int c_read(void *ctx, uint8_t addr, uint8_t reg, uint8_t *buf, size_t len)
{
    client_bus *c = ctx;
    if (c_slave(c, addr) != QIMU_SENSOR_OK) {
        return QIMU_BUS_ERR_IO;
    }
    if (c->io == 0) {
        struct i2c_msg m[2] = {{addr, 0, 1, &reg}, {addr, I2C_M_RD, (uint16_t)len, buf}};
        struct i2c_rdwr_ioctl_data d = {m, 2};
        int rc;
        c->transfers++;
        rc = ioctl(c->fd, I2C_RDWR, &d);
        if (rc < 0) {
            return map_errno(c, errno);
        }
        if (rc != 2) {
            c->shorts++;
            return QIMU_BUS_ERR_SHORT;
        }
        return QIMU_SENSOR_OK;
    }
    if (c->io == 1) {
        union i2c_smbus_data data;
        struct i2c_smbus_ioctl_data a = {I2C_SMBUS_READ, reg, 0, &data};
        c->transfers++;
        if (len == 1) {
            a.size = I2C_SMBUS_BYTE_DATA;
            if (ioctl(c->fd, I2C_SMBUS, &a) < 0) {
                return map_errno(c, errno);
            }
            buf[0] = data.byte;
            return QIMU_SENSOR_OK;
        }
        a.size = I2C_SMBUS_I2C_BLOCK_DATA;
        data.block[0] = (uint8_t)len;
        if (ioctl(c->fd, I2C_SMBUS, &a) < 0) {
            return map_errno(c, errno);
        }
        if (data.block[0] != len) {
            c->shorts++;
            return QIMU_BUS_ERR_SHORT;
        }
        memcpy(buf, &data.block[1], len);
        return QIMU_SENSOR_OK;
    }
    {
        ssize_t n;
        c->transfers++;
        if (write(c->fd, &reg, 1) != 1) {
            return map_errno(c, errno);
        }
        c->transfers++;
        n = read(c->fd, buf, len);
        if (n < 0) {
            return map_errno(c, errno);
        }
        if ((size_t)n != len) {
            c->shorts++;
            return QIMU_BUS_ERR_SHORT;
        }
        return QIMU_SENSOR_OK;
    }
}

static int c_write(void *ctx, uint8_t addr, uint8_t reg, uint8_t value)
{
    client_bus *c = ctx;
    uint8_t b[2] = {reg, value};
    if (c_slave(c, addr) != QIMU_SENSOR_OK) {
        return QIMU_BUS_ERR_IO;
    }
    c->transfers++;
    if (c->io == 0) {
        struct i2c_msg m = {addr, 0, 2, b};
        struct i2c_rdwr_ioctl_data d = {&m, 1};
        return ioctl(c->fd, I2C_RDWR, &d) == 1 ? QIMU_SENSOR_OK : map_errno(c, errno);
    }
    if (c->io == 1) {
        union i2c_smbus_data data;
        struct i2c_smbus_ioctl_data a = {I2C_SMBUS_WRITE, reg, I2C_SMBUS_BYTE_DATA, &data};
        data.byte = value;
        return ioctl(c->fd, I2C_SMBUS, &a) == 0 ? QIMU_SENSOR_OK : map_errno(c, errno);
    }
    return write(c->fd, b, 2) == 2 ? QIMU_SENSOR_OK : map_errno(c, errno);
}

static void c_delay(void *ctx, uint32_t us)
{
    struct timespec ts = {(time_t)(us / 1000000u), (long)(us % 1000000u) * 1000L};
    (void)ctx;
    nanosleep(&ts, NULL);
}

/* key=value lines of the counters file */
static long long counter(const char *path, const char *key)
{
    FILE *f = fopen(path, "r");
    char line[256];
    size_t n = strlen(key);
    long long v = -1;
    if (f == NULL) {
        return -1;
    }
    while (fgets(line, sizeof line, f) != NULL) {
        if (strncmp(line, key, n) == 0 && line[n] == '=') {
            v = atoll(line + n + 1);
        }
    }
    fclose(f);
    return v;
}

static int failures;

static void check(int ok, const char *what, long long got, long long want)
{
    if (!ok) {
        printf("FAIL: %s: %lld, want %lld\n", what, got, want);
        failures++;
    }
}

/* The error paths of the emulated node, and that other files still reach the C library. */
static void check_edges(client_bus *c, unsigned long funcs)
{
    struct i2c_msg m[I2C_RDWR_IOCTL_MAX_MSGS + 1];
    struct i2c_rdwr_ioctl_data d = {m, I2C_RDWR_IOCTL_MAX_MSGS + 1};
    union i2c_smbus_data data;
    struct i2c_smbus_ioctl_data a = {I2C_SMBUS_READ, 0x75, I2C_SMBUS_I2C_BLOCK_DATA, &data};
    uint8_t b[2] = {0x75, 0};
    int p[2], i2c = (funcs & I2C_FUNC_I2C) != 0;
    unsigned long other = 0;
    char ch = 'q';

    memset(m, 0, sizeof m);
    check(ioctl(c->fd, I2C_SLAVE, 0x80) < 0 && errno == EINVAL, "I2C_SLAVE 0x80", errno, EINVAL);
    check(ioctl(c->fd, I2C_TENBIT, 1) < 0 && errno == EINVAL, "I2C_TENBIT 1", errno, EINVAL);
    check(ioctl(c->fd, I2C_TENBIT, 0) == 0, "I2C_TENBIT 0", errno, 0);
    check(ioctl(c->fd, 0x1234, 0) < 0 && errno == ENOTTY, "unknown ioctl", errno, ENOTTY);
    check(ioctl(c->fd, I2C_RDWR, &d) < 0 && errno == (i2c ? EINVAL : EOPNOTSUPP),
          "I2C_RDWR with 43 messages", errno, i2c ? EINVAL : EOPNOTSUPP);
    m[0].flags = I2C_M_TEN;
    m[0].len = 1;
    m[0].buf = b;
    d.nmsgs = 1;
    check(ioctl(c->fd, I2C_RDWR, &d) < 0 && errno == (i2c ? EINVAL : EOPNOTSUPP), "I2C_RDWR 10-bit",
          errno, i2c ? EINVAL : EOPNOTSUPP);
    data.block[0] = 0;
    check(ioctl(c->fd, I2C_SMBUS, &a) < 0 && errno == EINVAL, "I2C block of 0", errno, EINVAL);
    data.block[0] = I2C_SMBUS_BLOCK_MAX + 1;
    check(ioctl(c->fd, I2C_SMBUS, &a) < 0 && errno == EINVAL, "I2C block of 33", errno, EINVAL);
    a.size = I2C_SMBUS_BLOCK_DATA;
    check(ioctl(c->fd, I2C_SMBUS, &a) < 0 && errno == EOPNOTSUPP, "SMBus block data", errno,
          EOPNOTSUPP);
    /* A quick write (what i2cdetect does) reaches the part: one transfer. */
    a.read_write = I2C_SMBUS_WRITE;
    a.size = I2C_SMBUS_QUICK;
    a.data = NULL;
    c->transfers++;
    check(ioctl(c->fd, I2C_SMBUS, &a) == 0, "SMBus quick write", errno, 0);
    if (!i2c) {
        check(read(c->fd, b, 1) < 0 && errno == EOPNOTSUPP, "read() without plain I2C", errno,
              EOPNOTSUPP);
        check(write(c->fd, b, 1) < 0 && errno == EOPNOTSUPP, "write() without plain I2C", errno,
              EOPNOTSUPP);
    }
    /* Everything else is the C library's. */
    check(open("/dev/i2c-250", O_RDWR) < 0 && errno == ENOENT, "another bus is not emulated", errno,
          ENOENT);
    check(pipe(p) == 0 && write(p[1], &ch, 1) == 1 && read(p[0], &ch, 1) == 1 && ch == 'q' &&
              ioctl(p[0], I2C_FUNCS, &other) < 0 && errno == ENOTTY && close(p[0]) == 0 &&
              close(p[1]) == 0,
          "a pipe still works", errno, 0);
}

static void usage(void)
{
    fprintf(stderr, "usage: i2cemu_client --bus N --addr A [--part NAME] --io rdwr|smbus|rw "
                    "--samples N [--trace FILE] [--counters FILE] [--lockstep] [--self-test] "
                    "[--until-gone] [--fifo] [--tol-lsb X] [--expect-stale] [--edges]\n");
    exit(2);
}

int main(int argc, char **argv)
{
    const char *part = NULL, *trace_path = NULL, *counters = NULL, *io = "rdwr";
    int bus = 1, addr = 0x68, lockstep = 0, self_test = 0, until_gone = 0, use_fifo = 0;
    long samples = 100;
    client_bus c = {0};
    qimu_bus qb = {c_read, c_write, c_delay, &c};
    qimu_sensor dev;
    qimu_sensor_config cfg;
    emu_trace trace = {0};
    char path[32], err[300];
    unsigned long funcs = 0;
    long got = 0, nodata = 0, nodata_run = 0, nack_run = 0, reprobes = 0, stalls = 0;
    long attempts = 0, skipped = 0, gone_run = 0, mismatches = 0, mags = 0;
    int expect_stale = 0, edges = 0, expect_mag = 0;
    size_t row = 0;
    int need_probe = 1, configured_once = 0, st_rc = 0;
    double worst_lsb = 0.0, tol_lsb = 0.5, rate_hz = 200.0;

    for (int i = 1; i < argc; i++) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (strcmp(a, "--lockstep") == 0) {
            lockstep = 1;
        } else if (strcmp(a, "--self-test") == 0) {
            self_test = 1;
        } else if (strcmp(a, "--until-gone") == 0) {
            until_gone = 1;
        } else if (strcmp(a, "--fifo") == 0) {
            use_fifo = 1;
        } else if (strcmp(a, "--expect-stale") == 0) {
            expect_stale = 1;
        } else if (strcmp(a, "--edges") == 0) {
            edges = 1;
        } else if (strcmp(a, "--expect-mag") == 0) {
            expect_mag = 1;
        } else if (v == NULL) {
            usage();
        } else if (strcmp(a, "--bus") == 0) {
            bus = atoi(v), i++;
        } else if (strcmp(a, "--addr") == 0) {
            addr = (int)strtol(v, NULL, 0), i++;
        } else if (strcmp(a, "--part") == 0) {
            part = v, i++;
        } else if (strcmp(a, "--io") == 0) {
            io = v, i++;
        } else if (strcmp(a, "--samples") == 0) {
            samples = atol(v), i++;
        } else if (strcmp(a, "--trace") == 0) {
            trace_path = v, i++;
        } else if (strcmp(a, "--tol-lsb") == 0) {
            tol_lsb = atof(v), i++;
        } else if (strcmp(a, "--rate") == 0) {
            rate_hz = atof(v), i++;
        } else if (strcmp(a, "--counters") == 0) {
            counters = v, i++;
        } else {
            usage();
        }
    }
    c.io = strcmp(io, "rdwr") == 0    ? 0
           : strcmp(io, "smbus") == 0 ? 1
           : strcmp(io, "rw") == 0    ? 2
                                      : -1;
    if (c.io < 0 || (part != NULL && qimu_sensor_driver_find(part) == NULL) || samples < 1) {
        usage();
    }
    if (trace_path != NULL && emu_trace_load(&trace, trace_path, err, sizeof err) != 0) {
        fprintf(stderr, "i2cemu_client: %s\n", err);
        return 2;
    }
    snprintf(path, sizeof path, "/dev/i2c-%d", bus);
    c.fd = open(path, O_RDWR | O_CLOEXEC);
    if (c.fd < 0) {
        fprintf(stderr, "i2cemu_client: %s: %s\n", path, strerror(errno));
        return 1;
    }
    c.slave = addr;
    if (ioctl(c.fd, I2C_FUNCS, &funcs) < 0 || ioctl(c.fd, I2C_SLAVE, addr) < 0) {
        fprintf(stderr, "i2cemu_client: %s: ioctl: %s\n", path, strerror(errno));
        return 1;
    }
    if (edges) {
        check_edges(&c, funcs);
    }
    /* An adapter without plain I2C must be driven with SMBus I2C-block reads. */
    if (!(funcs & I2C_FUNC_I2C) && c.io != 1) {
        struct i2c_rdwr_ioctl_data d = {NULL, 0};
        check(ioctl(c.fd, I2C_RDWR, &d) < 0 && errno == EOPNOTSUPP, "I2C_RDWR refused", 0, 0);
        c.io = 1;
    }
    qimu_sensor_init(&dev, &qb, (uint8_t)addr, part != NULL ? qimu_sensor_driver_find(part) : NULL);
    qimu_sensor_config_default(&cfg);
    cfg.odr_hz = (float)rate_hz;
    cfg.fifo = use_fifo;

    while (got < samples && attempts < 100000) {
        qimu_sensor_sample s[8];
        size_t n = 1;
        int rc;
        attempts++;
        if (need_probe) {
            rc = qimu_sensor_probe(&dev);
            if (rc == QIMU_SENSOR_OK) {
                rc = qimu_sensor_configure(&dev, &cfg);
            }
            if (rc != QIMU_SENSOR_OK) {
                if (until_gone && ++gone_run >= 20) {
                    break;
                }
                continue;
            }
            gone_run = 0;
            need_probe = 0;
            nack_run = 0;
            reprobes += configured_once;
            configured_once = 1;
            if (self_test) {
                qimu_sensor_selftest r;
                st_rc = qimu_sensor_self_test(&dev, &r);
                printf("self-test: %s gyro ratio %.3f %.3f %.3f accel ratio %.3f %.3f %.3f\n",
                       qimu_sensor_strerror(st_rc), (double)r.gyro_ratio[0],
                       (double)r.gyro_ratio[1], (double)r.gyro_ratio[2], (double)r.accel_ratio[0],
                       (double)r.accel_ratio[1], (double)r.accel_ratio[2]);
                break;
            }
        }
        if (use_fifo) {
            rc = qimu_sensor_fifo_read(&dev, s, 8, &n);
        } else {
            rc = qimu_sensor_data_ready(&dev);
            if (rc == QIMU_SENSOR_OK) {
                rc = qimu_sensor_read(&dev, s);
            }
        }
        if (rc == QIMU_SENSOR_ERR_NO_DATA) {
            nodata++;
            if (++nodata_run >= 50) {
                stalls++;
                nodata_run = 0;
                need_probe = 1;
            }
            if (!lockstep) {
                c_delay(NULL, 500);
            }
            continue;
        }
        nodata_run = 0;
        if (rc == QIMU_BUS_ERR_NACK) {
            if (++nack_run >= 3) {
                need_probe = 1;
            }
            continue;
        }
        nack_run = 0;
        if (rc != QIMU_SENSOR_OK) {
            continue;
        }
        for (size_t j = 0; j < n && got < samples; j++, got++) {
            /* The sample is a trace row at or after the last one matched. */
            size_t k;
            int matched = 0;
            if (trace.n == 0 || expect_stale) {
                continue;
            }
            /* (modulo the trace length: QIMU_I2CEMU_END=loop starts it again) */
            for (k = 0; k < 64 && !matched; k++) {
                const emu_sample *t = &trace.rows[(row + k) % trace.n];
                double e = 0.0;
                for (int ax = 0; ax < 3; ax++) {
                    double eg =
                        fabs(s[j].gyro_rad_s[ax] - t->gyro_rad_s[ax]) / dev.gyro_rad_s_per_lsb;
                    double ea =
                        fabs(s[j].accel_m_s2[ax] - t->accel_m_s2[ax]) / dev.accel_m_s2_per_lsb;
                    e = fmax(e, fmax(eg, ea));
                }
                if (e <= tol_lsb + 1e-3) {
                    matched = 1;
                    if (s[j].has_mag) {
                        /* The magnetometer value is the latest one up to the matched row (an
                         * unread one stays until it is read). */
                        size_t r0 = (row + k) % trace.n, back = 0;
                        const qimu_trace_row *full = &trace.full[r0];
                        double em = 0.0;
                        while (!full->has_mag && back++ < 16) {
                            full = &trace.full[(r0 + trace.n - back) % trace.n];
                        }
                        /* One LSB of the part: its scale times its largest sensitivity
                         * adjustment (the AK8963's fuse ROM). */
                        double mlsb = dev.mag_ut_per_lsb *
                                      fmax(fmax(dev.mag_adjust[0], dev.mag_adjust[1]),
                                           dev.mag_adjust[2]);
                        for (int ax = 0; ax < 3 && full->has_mag; ax++) {
                            em = fmax(em, fabs(s[j].mag_ut[ax] - full->mag_ut[ax]) / mlsb);
                        }
                        check(full->has_mag && em <= tol_lsb + 1e-3, "mag sample matches its row",
                              got, (long long)r0);
                        mags++;
                    }
                    skipped += (long)k;
                    row = (row + k + 1) % trace.n;
                    worst_lsb = fmax(worst_lsb, e);
                }
            }
            if (!matched && mismatches++ < 5) {
                check(0, "sample matches a later trace row (sample, row)", got, (long long)row);
            }
            failures += !matched;
        }
    }
    if (close(c.fd) != 0) {
        perror("close");
        failures++;
    }
    printf("client: samples=%ld transfers=%" PRIu64 " enxio=%" PRIu64 " eio=%" PRIu64
           " etimedout=%" PRIu64 " eagain=%" PRIu64 " short=%" PRIu64
           " nodata=%ld reprobes=%ld stalls=%ld skipped_rows=%ld worst_lsb=%.4f mag_samples=%ld\n",
           got, c.transfers, c.enxio, c.eio, c.etimedout, c.eagain, c.shorts, nodata, reprobes,
           stalls, skipped, worst_lsb, mags);
    check(c.other == 0, "unexpected errno values", (long long)c.other, 0);
    if (counters != NULL) {
        long long inj_nack = counter(counters, "injected_nack");
        long long inj_vanish = counter(counters, "injected_vanish");
        long long wrong = counter(counters, "wrong_addr"), endn = counter(counters, "end_nacks");
        check(inj_nack >= 0, "counters file readable", inj_nack, 0);
        check(counter(counters, "transfers") == (long long)c.transfers, "transfers",
              counter(counters, "transfers"), (long long)c.transfers);
        check((long long)c.enxio == inj_nack + inj_vanish + wrong + endn, "ENXIO seen",
              (long long)c.enxio, inj_nack + inj_vanish + wrong + endn);
        check((long long)c.eio == counter(counters, "injected_eio"), "EIO seen", (long long)c.eio,
              counter(counters, "injected_eio"));
        check((long long)c.etimedout == counter(counters, "injected_timeout"), "ETIMEDOUT seen",
              (long long)c.etimedout, counter(counters, "injected_timeout"));
        check((long long)c.eagain == counter(counters, "injected_again"), "EAGAIN seen",
              (long long)c.eagain, counter(counters, "injected_again"));
        check((long long)c.shorts == counter(counters, "injected_short"), "short reads seen",
              (long long)c.shorts, counter(counters, "injected_short"));
        check(reprobes + stalls == counter(counters, "returns") || until_gone,
              "re-probes after the device came back", reprobes + stalls,
              counter(counters, "returns"));
        check(reprobes + stalls >= counter(counters, "vanish_episodes") || until_gone,
              "re-probes per vanish", reprobes + stalls, counter(counters, "vanish_episodes"));
        if (lockstep && !self_test && !use_fifo && !until_gone) {
            /* In lockstep a poll finds no data only while data-ready is held low. */
            check(nodata == counter(counters, "injected_drdy_low"), "polls without data", nodata,
                  counter(counters, "injected_drdy_low"));
            /* With a magnetometer a failed mag read loses a sample whose outputs were read. */
            check(dev.mag_addr != 0 ? got <= counter(counters, "samples_consumed")
                                    : got == counter(counters, "samples_consumed"),
                  "samples consumed", got, counter(counters, "samples_consumed"));
            if (counter(counters, "vanish_episodes") == 0 && !until_gone && trace.n > 0) {
                /* Rows are skipped only when data-ready was held low past a sample. */
                check(skipped == counter(counters, "samples_overwritten"), "rows skipped", skipped,
                      counter(counters, "samples_overwritten"));
            }
        }
    }
    if (expect_stale && counters != NULL) {
        /* More samples read than the part had: data-ready said yes without new data. */
        check(got > counter(counters, "samples_consumed"), "stale samples read", got,
              counter(counters, "samples_consumed"));
    }
    if (!until_gone && !self_test) {
        check(got == samples, "samples read", got, samples);
    }
    if (expect_mag) {
        /* The trace's magnetometer rows (a quarter of them in the committed traces) came
         * through, each matched to its row above. */
        check(mags >= got / 8 && mags > 0, "magnetometer samples", mags, got);
    }
    emu_trace_free(&trace);
    if (self_test && st_rc != QIMU_SENSOR_OK) {
        return failures ? 1 : 3; /* 3: the self-test failed (checked by the script) */
    }
    return failures ? 1 : 0;
}
