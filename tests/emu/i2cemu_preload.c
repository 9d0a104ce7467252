/* SPDX-License-Identifier: MIT */
/*
 * libqimu_i2cemu.so: an LD_PRELOAD library that makes one /dev/i2c-N device node appear to any
 * process, with one emulated IMU (emu_imu.h) on it, fed from a trace. Every other path and fd
 * goes to the C library unchanged.
 *
 *     LD_PRELOAD=build/host/lib/libqimu_i2cemu.so QIMU_I2CEMU_TRACE=tests/data/x.csv.gz prog
 *
 * Intercepted: open, open64, openat, openat64 (and the _FORTIFY_SOURCE __open*_2 forms), close,
 * ioctl, read, write. Opening the node returns a real fd (an eventfd) that the library maps to
 * the emulated bus, so poll/dup-free code, fcntl(F_GETFD) and Python's os.open + fcntl.ioctl
 * (smbus2) work. ioctl requests: I2C_FUNCS, I2C_SLAVE, I2C_SLAVE_FORCE, I2C_RDWR (at most 42
 * messages, 7-bit addresses), I2C_SMBUS (quick, byte, byte data, word data, I2C block data up
 * to 32 bytes; block[0] is set to the bytes read), I2C_TENBIT (0 only), I2C_PEC, I2C_RETRIES,
 * I2C_TIMEOUT; others fail with ENOTTY. read()/write() are plain I2C transfers to the address
 * set with I2C_SLAVE. Errors are the kernel's: ENXIO for no ACK, EIO, ETIMEDOUT, EOPNOTSUPP for
 * a transfer type the adapter lacks, EINVAL for bad arguments.
 *
 * Environment (read when the node is first opened; a bad value fails that open with EINVAL
 * and a one-line message on stderr):
 *   QIMU_I2CEMU_BUS       N of /dev/i2c-N                               default 1
 *   QIMU_I2CEMU_PART      mpu6050 | mpu6500 | icm42688 | lsm6dsox | lsm6dsox+lis3mdl |
 *                         mpu9250 | icm20948 (with their magnetometer at 0x0C, on the host bus
 *                         only in pass-through)                         default mpu6050
 *   QIMU_I2CEMU_ADDR      7-bit address (0x68 or 104)        default 0x68 (LSM6DSOX: 0x6A)
 *   QIMU_I2CEMU_MAG_ADDR  the LIS3MDL's address with lsm6dsox+lis3mdl   default 0x1C
 *   QIMU_I2CEMU_TRACE     trace file (.csv or .csv.gz); one row per sample of the part
 *                         default: at rest, level (0 rad/s, +1 g on z, 22 uT north, -45 uT up)
 *   QIMU_I2CEMU_FUNCS     i2c: plain I2C + SMBus; smbus: SMBus only (no I2C_RDWR, read, write:
 *                         callers must use SMBus I2C-block reads of at most 32 bytes)
 *                                                                       default i2c
 *   QIMU_I2CEMU_TIME      real: sample k of a run is ready at t0 + k / ODR on CLOCK_MONOTONIC
 *                         (t0: when the part starts measuring or changes rate); lockstep: a
 *                         new sample as soon as the previous one was read (deterministic)
 *                                                                       default real
 *   QIMU_I2CEMU_END       after the last trace row: hold (keep the last sample, no new
 *                         data-ready), loop (start again), nack (the device stops answering)
 *                                                                       default hold
 *   QIMU_I2CEMU_FAULTS    faults by transfer number, e.g. "eio@50x2,vanish@200x30,nack@9/100"
 *                         (kinds nack eio timeout again short drdy_low drdy_high vanish; see
 *                         emu_bus.h); a transfer is one ioctl(I2C_RDWR or I2C_SMBUS), read()
 *                         or write() on the node               default none
 *   QIMU_I2CEMU_ST_SCALE  "G,A": self-test response / factory response     default 1,1
 *   QIMU_I2CEMU_TEMP_C    die temperature reported [degC]                default 25
 *   QIMU_I2CEMU_SERVED    file to which every sample whose data registers were read is written
 *                         as a trace (docs/trace-format.md): the trace row's time, truth and
 *                         flags with the values the part reported (counts x scale), so that a
 *                         program's output can be compared with qimu-replay on exactly what it
 *                         read; needs QIMU_I2CEMU_TRACE; FIFO reads are not recorded
 *                                                                       default none
 *   QIMU_I2CEMU_COUNTERS  file the counters are written to (key=value lines, emu_bus.h
 *                         names plus the calls seen here) at every close of the node and at
 *                         exit                                  default none
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <errno.h>
#include <fcntl.h>
#include <inttypes.h>
#include <linux/i2c-dev.h>
#include <linux/i2c.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/eventfd.h>
#include <sys/ioctl.h>
#include <time.h>
#include <unistd.h>

#include "emu_bus.h"
#include "emu_imu.h"
#include "emu_trace.h"

#define MAX_FDS 16

typedef struct {
    int fd; /* -1: free */
    uint16_t addr;
} emu_fd;

static struct {
    pthread_mutex_t lock;
    int inited, failed;
    char path[64];
    unsigned long funcs;
    emu_imu imu;
    emu_bus bus;
    emu_trace trace;
    int have_trace;
    double t0;
    char counters_path[1024];
    FILE *served;
    uint64_t served_consumed;
    emu_fd fds[MAX_FDS];
    uint64_t opens, closes, ioctl_funcs, ioctl_slave, ioctl_rdwr, ioctl_smbus, reads, writes,
        einval, eopnotsupp, enotty;
} g = {.lock = PTHREAD_RECURSIVE_MUTEX_INITIALIZER_NP}; /* recursive: the C library may call
                                                           back into read/write/open */

static int (*real_open)(const char *, int, ...);
static int (*real_open64)(const char *, int, ...);
static int (*real_openat)(int, const char *, int, ...);
static int (*real_openat64)(int, const char *, int, ...);
static int (*real_close)(int);
static int (*real_ioctl)(int, unsigned long, ...);
static ssize_t (*real_read)(int, void *, size_t);
static ssize_t (*real_write)(int, const void *, size_t);

static void resolve(void)
{
    if (real_close != NULL) {
        return;
    }
    real_open = (int (*)(const char *, int, ...))dlsym(RTLD_NEXT, "open");
    real_open64 = (int (*)(const char *, int, ...))dlsym(RTLD_NEXT, "open64");
    real_openat = (int (*)(int, const char *, int, ...))dlsym(RTLD_NEXT, "openat");
    real_openat64 = (int (*)(int, const char *, int, ...))dlsym(RTLD_NEXT, "openat64");
    real_ioctl = (int (*)(int, unsigned long, ...))dlsym(RTLD_NEXT, "ioctl");
    real_read = (ssize_t(*)(int, void *, size_t))dlsym(RTLD_NEXT, "read");
    real_write = (ssize_t(*)(int, const void *, size_t))dlsym(RTLD_NEXT, "write");
    real_close = (int (*)(int))dlsym(RTLD_NEXT, "close");
}

static double mono_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

static double now_s(void)
{
    return mono_s() - g.t0;
}

static int at_rest(void *ctx, emu_sample *out)
{
    (void)ctx;
    memset(out, 0, sizeof *out);
    out->accel_m_s2[2] = 9.80665;
    out->mag_ut[1] = 22.0; /* a level ENU field, 50 uT at 64 deg inclination */
    out->mag_ut[2] = -45.0;
    out->has_mag = 1;
    out->row = -1;
    return 1;
}

static int config_error(const char *fmt, const char *value)
{
    fprintf(stderr, "qimu-i2cemu: ");
    fprintf(stderr, fmt, value);
    fputc('\n', stderr);
    g.failed = 1;
    return -1;
}

static const char *env(const char *name, const char *def)
{
    const char *v = getenv(name);
    return v != NULL && *v != '\0' ? v : def;
}

/* Reads the environment once; -1 when it is invalid. Called with the lock held. */
static int init_once(void)
{
    const char *v;
    char *end;
    long bus, addr;
    emu_part part;
    emu_time_mode mode;
    char err[400];

    if (g.inited) {
        return g.failed ? -1 : 0;
    }
    g.inited = 1;
    for (int i = 0; i < MAX_FDS; i++) {
        g.fds[i].fd = -1;
    }
    g.t0 = mono_s();
    v = env("QIMU_I2CEMU_BUS", "1");
    bus = strtol(v, &end, 10);
    if (*end != '\0' || bus < 0 || bus > 255) {
        return config_error("QIMU_I2CEMU_BUS '%s': want a bus number 0 ... 255", v);
    }
    snprintf(g.path, sizeof g.path, "/dev/i2c-%ld", bus);
    v = env("QIMU_I2CEMU_PART", "mpu6050");
    part = emu_part_from_name(v);
    if (part == 0) {
        return config_error("QIMU_I2CEMU_PART '%s': want mpu6050, mpu6500, icm42688, lsm6dsox, "
                            "lsm6dsox+lis3mdl, mpu9250 or icm20948",
                            v);
    }
    v = env("QIMU_I2CEMU_ADDR", part == EMU_PART_LSM6DSOX ? "0x6A" : "0x68");
    addr = strtol(v, &end, 0);
    if (*end != '\0' || addr < 0x03 || addr > 0x77) {
        return config_error("QIMU_I2CEMU_ADDR '%s': want a 7-bit address 0x03 ... 0x77", v);
    }
    v = env("QIMU_I2CEMU_FUNCS", "i2c");
    g.funcs = I2C_FUNC_SMBUS_QUICK | I2C_FUNC_SMBUS_BYTE | I2C_FUNC_SMBUS_BYTE_DATA |
              I2C_FUNC_SMBUS_WORD_DATA | I2C_FUNC_SMBUS_I2C_BLOCK;
    if (strcmp(v, "i2c") == 0) {
        g.funcs |= I2C_FUNC_I2C;
    } else if (strcmp(v, "smbus") != 0) {
        return config_error("QIMU_I2CEMU_FUNCS '%s': want i2c or smbus", v);
    }
    v = env("QIMU_I2CEMU_TIME", "real");
    if (strcmp(v, "real") == 0) {
        mode = EMU_TIME_CLOCKED;
    } else if (strcmp(v, "lockstep") == 0) {
        mode = EMU_TIME_LOCKSTEP;
    } else {
        return config_error("QIMU_I2CEMU_TIME '%s': want real or lockstep", v);
    }
    v = env("QIMU_I2CEMU_TRACE", NULL);
    if (v != NULL) {
        if (emu_trace_load(&g.trace, v, err, sizeof err) != 0) {
            return config_error("QIMU_I2CEMU_TRACE: %s", err);
        }
        g.have_trace = 1;
        emu_imu_init(&g.imu, part, mode, emu_trace_next, &g.trace);
    } else {
        emu_imu_init(&g.imu, part, mode, at_rest, NULL);
    }
    emu_bus_init(&g.bus, &g.imu, (uint8_t)addr);
    if (strstr(env("QIMU_I2CEMU_PART", ""), "+lis3mdl") != NULL) {
        v = env("QIMU_I2CEMU_MAG_ADDR", "0x1C");
        addr = strtol(v, &end, 0);
        if (*end != '\0' || addr < 0x03 || addr > 0x77 || addr == g.bus.addr) {
            return config_error("QIMU_I2CEMU_MAG_ADDR '%s': want another 7-bit address", v);
        }
        g.bus.mag_addr = (uint8_t)addr;
    }
    v = env("QIMU_I2CEMU_END", "hold");
    if (strcmp(v, "loop") == 0) {
        g.trace.loop = 1;
    } else if (strcmp(v, "nack") == 0) {
        g.bus.end_mode = EMU_END_NACK;
    } else if (strcmp(v, "hold") != 0) {
        return config_error("QIMU_I2CEMU_END '%s': want hold, loop or nack", v);
    }
    v = env("QIMU_I2CEMU_FAULTS", NULL);
    if (v != NULL && emu_bus_add_faults(&g.bus, v, err, sizeof err) != 0) {
        return config_error("QIMU_I2CEMU_FAULTS: %s", err);
    }
    v = env("QIMU_I2CEMU_ST_SCALE", NULL);
    if (v != NULL) {
        double a, b;
        char c;
        if (sscanf(v, "%lf,%lf%c", &a, &b, &c) != 2 || !(a >= 0.0) || !(b >= 0.0)) {
            return config_error("QIMU_I2CEMU_ST_SCALE '%s': want GYRO,ACCEL (e.g. 1,1)", v);
        }
        g.imu.st_gyro_scale = a;
        g.imu.st_accel_scale = b;
    }
    v = env("QIMU_I2CEMU_TEMP_C", NULL);
    if (v != NULL) {
        g.imu.temp_c = strtod(v, &end);
        if (*end != '\0') {
            return config_error("QIMU_I2CEMU_TEMP_C '%s': want a number", v);
        }
    }
    v = env("QIMU_I2CEMU_SERVED", NULL);
    if (v != NULL) {
        if (!g.have_trace) {
            return config_error("QIMU_I2CEMU_SERVED '%s' needs QIMU_I2CEMU_TRACE", v);
        }
        g.served = fopen(v, "w");
        if (g.served == NULL) {
            return config_error("QIMU_I2CEMU_SERVED '%s': cannot write", v);
        }
        emu_trace_write_header(&g.trace, g.served, env("QIMU_I2CEMU_PART", "mpu6050"));
    }
    v = env("QIMU_I2CEMU_COUNTERS", "");
    snprintf(g.counters_path, sizeof g.counters_path, "%s", v);
    return 0;
}

static void write_counters(void)
{
    char tmp[1100];
    FILE *f;
    if (g.served != NULL) {
        fflush(g.served);
    }
    if (!g.inited || g.failed || g.counters_path[0] == '\0') {
        return;
    }
    snprintf(tmp, sizeof tmp, "%s.tmp", g.counters_path);
    f = fopen(tmp, "w");
    if (f == NULL) {
        return;
    }
    emu_bus_dump(&g.bus, f);
    fprintf(f,
            "opens=%" PRIu64 "\ncloses=%" PRIu64 "\nioctl_funcs=%" PRIu64 "\nioctl_slave=%" PRIu64
            "\nioctl_rdwr=%" PRIu64 "\nioctl_smbus=%" PRIu64 "\nreads=%" PRIu64 "\nwrites=%" PRIu64
            "\neinval=%" PRIu64 "\neopnotsupp=%" PRIu64 "\nenotty=%" PRIu64 "\n",
            g.opens, g.closes, g.ioctl_funcs, g.ioctl_slave, g.ioctl_rdwr, g.ioctl_smbus, g.reads,
            g.writes, g.einval, g.eopnotsupp, g.enotty);
    if (fclose(f) == 0) {
        rename(tmp, g.counters_path);
    }
}

__attribute__((destructor)) static void at_exit_dump(void)
{
    pthread_mutex_lock(&g.lock);
    write_counters();
    pthread_mutex_unlock(&g.lock);
}

static emu_fd *find_fd(int fd)
{
    if (fd < 0 || !g.inited) {
        return NULL;
    }
    for (int i = 0; i < MAX_FDS; i++) {
        if (g.fds[i].fd == fd) {
            return &g.fds[i];
        }
    }
    return NULL;
}

/* 1 when path is the emulated node; the environment is read at the first /dev/i2c-* open, and
 * when it is invalid every /dev/i2c-* open fails (EINVAL), so the error is not missed. */
static int is_node(const char *path)
{
    int yes;
    if (path == NULL || strncmp(path, "/dev/i2c-", 9) != 0) {
        return 0;
    }
    pthread_mutex_lock(&g.lock);
    yes = init_once() != 0 || strcmp(path, g.path) == 0;
    pthread_mutex_unlock(&g.lock);
    return yes;
}

static int open_node(int flags)
{
    int fd = -1;
    pthread_mutex_lock(&g.lock);
    if (init_once() != 0) {
        errno = EINVAL;
    } else {
        int slot = -1;
        for (int i = 0; i < MAX_FDS; i++) {
            if (g.fds[i].fd < 0) {
                slot = i;
                break;
            }
        }
        if (slot < 0) {
            errno = EMFILE;
        } else {
            fd = eventfd(0, (flags & O_CLOEXEC) ? EFD_CLOEXEC : 0);
            if (fd >= 0) {
                g.fds[slot].fd = fd;
                g.fds[slot].addr = 0;
                g.opens++;
            }
        }
    }
    pthread_mutex_unlock(&g.lock);
    return fd;
}

#define OPEN_BODY(real, ...)                                                                       \
    do {                                                                                           \
        mode_t mode = 0;                                                                           \
        resolve();                                                                                 \
        if ((flags & O_CREAT) || (flags & O_TMPFILE) == O_TMPFILE) {                               \
            va_list ap;                                                                            \
            va_start(ap, flags);                                                                   \
            mode = (mode_t)va_arg(ap, int);                                                        \
            va_end(ap);                                                                            \
        }                                                                                          \
        if (is_node(path)) {                                                                       \
            return open_node(flags);                                                               \
        }                                                                                          \
        return real(__VA_ARGS__, mode);                                                            \
    } while (0)

int open(const char *path, int flags, ...)
{
    OPEN_BODY(real_open, path, flags);
}

int open64(const char *path, int flags, ...)
{
    OPEN_BODY(real_open64, path, flags);
}

int openat(int dirfd, const char *path, int flags, ...)
{
    OPEN_BODY(real_openat, dirfd, path, flags);
}

int openat64(int dirfd, const char *path, int flags, ...)
{
    OPEN_BODY(real_openat64, dirfd, path, flags);
}

int __open_2(const char *path, int flags);
int __open_2(const char *path, int flags)
{
    return open(path, flags);
}

int __open64_2(const char *path, int flags);
int __open64_2(const char *path, int flags)
{
    return open64(path, flags);
}

int __openat_2(int dirfd, const char *path, int flags);
int __openat_2(int dirfd, const char *path, int flags)
{
    return openat(dirfd, path, flags);
}

int __openat64_2(int dirfd, const char *path, int flags);
int __openat64_2(int dirfd, const char *path, int flags)
{
    return openat64(dirfd, path, flags);
}

/* For the GPIO emulator beside this one (tests/linux/gpioemu_preload.c): the data-ready
 * pulses of the part's INT pin so far, after producing the samples due now (real time; in
 * lockstep only transfers move the part on). */
uint64_t qimu_i2cemu_int_pulses(void);
uint64_t qimu_i2cemu_int_pulses(void)
{
    uint64_t n = 0;
    pthread_mutex_lock(&g.lock);
    if (g.inited && !g.failed) {
        if (g.imu.time_mode == EMU_TIME_CLOCKED && !g.bus.vanished) {
            emu_imu_advance(&g.imu, now_s());
        }
        n = g.imu.n.int_pulses;
    }
    pthread_mutex_unlock(&g.lock);
    return n;
}

int close(int fd)
{
    emu_fd *e;
    resolve();
    pthread_mutex_lock(&g.lock);
    e = find_fd(fd);
    if (e != NULL) {
        e->fd = -1;
        g.closes++;
        write_counters();
    }
    pthread_mutex_unlock(&g.lock);
    return real_close(fd);
}

/* One transfer on the emulated bus: 0, 1 (short) or -errno. Called with the lock held. */
static int xfer(emu_msg *m, size_t n)
{
    int rc = emu_bus_transfer(&g.bus, now_s(), m, n);
    if (g.served != NULL && g.imu.n.consumed != g.served_consumed && g.imu.cur.row >= 0) {
        double gyro[3], accel[3], gs = emu_imu_gyro_scale(&g.imu), as = emu_imu_accel_scale(&g.imu);
        for (int k = 0; k < 3; k++) {
            gyro[k] = g.imu.latched_gyro[k] * gs;
            accel[k] = g.imu.latched_accel[k] * as;
        }
        emu_trace_write_row(&g.trace, g.served, (size_t)g.imu.cur.row, gyro, accel);
    }
    g.served_consumed = g.imu.n.consumed;
    return rc;
}

static int fail_errno(int err)
{
    if (err == EINVAL) {
        g.einval++;
    } else if (err == EOPNOTSUPP) {
        g.eopnotsupp++;
    } else if (err == ENOTTY) {
        g.enotty++;
    }
    errno = err;
    return -1;
}

static int do_rdwr(emu_fd *e, struct i2c_rdwr_ioctl_data *d)
{
    emu_msg m[I2C_RDWR_IOCTL_MAX_MSGS];
    int rc;
    (void)e;
    g.ioctl_rdwr++;
    if (!(g.funcs & I2C_FUNC_I2C)) {
        return fail_errno(EOPNOTSUPP);
    }
    if (d == NULL || d->msgs == NULL || d->nmsgs == 0 || d->nmsgs > I2C_RDWR_IOCTL_MAX_MSGS) {
        return fail_errno(EINVAL);
    }
    for (unsigned i = 0; i < d->nmsgs; i++) {
        const struct i2c_msg *im = &d->msgs[i];
        if ((im->flags & I2C_M_TEN) || im->len > 8192 || (im->len > 0 && im->buf == NULL)) {
            return fail_errno(EINVAL);
        }
        m[i].addr = (uint8_t)im->addr;
        m[i].read = (im->flags & I2C_M_RD) != 0;
        m[i].buf = im->buf;
        m[i].len = im->len;
        if (im->addr > 0x7F) {
            m[i].addr = 0xFF; /* no device there */
        }
    }
    rc = xfer(m, d->nmsgs);
    if (rc < 0) {
        return fail_errno(-rc);
    }
    if (rc == 1) {
        /* i2c_transfer() reports the messages done: the short one is not. */
        unsigned done = 0;
        while (done < d->nmsgs && m[done].done == m[done].len) {
            done++;
        }
        return (int)done;
    }
    return (int)d->nmsgs;
}

static int do_smbus(emu_fd *e, struct i2c_smbus_ioctl_data *a)
{
    uint8_t w[I2C_SMBUS_BLOCK_MAX + 2];
    emu_msg m[2];
    size_t n;
    int rc, rd;
    unsigned long need;

    g.ioctl_smbus++;
    if (a == NULL) {
        return fail_errno(EINVAL);
    }
    rd = a->read_write == I2C_SMBUS_READ;
    if (a->read_write != I2C_SMBUS_READ && a->read_write != I2C_SMBUS_WRITE) {
        return fail_errno(EINVAL);
    }
    switch (a->size) {
    case I2C_SMBUS_QUICK:
        need = I2C_FUNC_SMBUS_QUICK;
        break;
    case I2C_SMBUS_BYTE:
        need = rd ? I2C_FUNC_SMBUS_READ_BYTE : I2C_FUNC_SMBUS_WRITE_BYTE;
        break;
    case I2C_SMBUS_BYTE_DATA:
        need = rd ? I2C_FUNC_SMBUS_READ_BYTE_DATA : I2C_FUNC_SMBUS_WRITE_BYTE_DATA;
        break;
    case I2C_SMBUS_WORD_DATA:
        need = rd ? I2C_FUNC_SMBUS_READ_WORD_DATA : I2C_FUNC_SMBUS_WRITE_WORD_DATA;
        break;
    case I2C_SMBUS_I2C_BLOCK_BROKEN:
    case I2C_SMBUS_I2C_BLOCK_DATA:
        need = rd ? I2C_FUNC_SMBUS_READ_I2C_BLOCK : I2C_FUNC_SMBUS_WRITE_I2C_BLOCK;
        break;
    default:
        need = 0; /* block data, process calls: not offered */
    }
    if (need == 0 || (g.funcs & need) != need) {
        return fail_errno(EOPNOTSUPP);
    }
    if (a->size != I2C_SMBUS_QUICK && !(a->size == I2C_SMBUS_BYTE && !rd) && a->data == NULL) {
        return fail_errno(EINVAL);
    }
    memset(m, 0, sizeof m);
    m[0].addr = m[1].addr = (uint8_t)e->addr;
    m[0].buf = w;
    w[0] = a->command;
    switch (a->size) {
    case I2C_SMBUS_QUICK:
        m[0].len = 0;
        m[0].read = rd;
        n = 1;
        break;
    case I2C_SMBUS_BYTE:
        if (rd) {
            m[0].read = 1;
            m[0].buf = &a->data->byte;
            m[0].len = 1;
        } else {
            m[0].len = 1;
        }
        n = 1;
        break;
    case I2C_SMBUS_BYTE_DATA:
    case I2C_SMBUS_WORD_DATA: {
        size_t len = a->size == I2C_SMBUS_BYTE_DATA ? 1 : 2;
        if (rd) {
            m[0].len = 1;
            m[1].read = 1;
            m[1].buf = w + 1;
            m[1].len = len;
            n = 2;
        } else {
            w[1] = len == 1 ? a->data->byte : (uint8_t)(a->data->word & 0xFFu);
            w[2] = (uint8_t)(a->data->word >> 8);
            m[0].len = 1 + len;
            n = 1;
        }
        rc = xfer(m, n);
        if (rc < 0) {
            return fail_errno(-rc);
        }
        if (rc == 1) {
            return fail_errno(EIO); /* a short SMBus word read has no other way to show */
        }
        if (rd && len == 1) {
            a->data->byte = w[1];
        } else if (rd) {
            a->data->word = (uint16_t)(w[1] | w[2] << 8); /* SMBus words: low byte first */
        }
        return 0;
    }
    default: { /* I2C block */
        size_t len = a->data->block[0];
        if (len == 0 || len > I2C_SMBUS_BLOCK_MAX) {
            return fail_errno(EINVAL);
        }
        if (rd) {
            m[0].len = 1;
            m[1].read = 1;
            m[1].buf = &a->data->block[1];
            m[1].len = len;
            n = 2;
        } else {
            memcpy(w + 1, &a->data->block[1], len);
            m[0].len = 1 + len;
            n = 1;
        }
        rc = xfer(m, n);
        if (rc < 0) {
            return fail_errno(-rc);
        }
        if (rd) {
            a->data->block[0] = (uint8_t)m[1].done;
        }
        return 0;
    }
    }
    rc = xfer(m, n);
    return rc < 0 ? fail_errno(-rc) : 0;
}

int ioctl(int fd, unsigned long request, ...)
{
    va_list ap;
    void *arg;
    emu_fd *e;
    int rc;

    va_start(ap, request);
    arg = va_arg(ap, void *);
    va_end(ap);
    resolve();
    pthread_mutex_lock(&g.lock);
    e = find_fd(fd);
    if (e == NULL) {
        pthread_mutex_unlock(&g.lock);
        return real_ioctl(fd, request, arg);
    }
    switch (request) {
    case I2C_FUNCS:
        g.ioctl_funcs++;
        if (arg == NULL) {
            rc = fail_errno(EINVAL);
        } else {
            *(unsigned long *)arg = g.funcs;
            rc = 0;
        }
        break;
    case I2C_SLAVE:
    case I2C_SLAVE_FORCE:
        g.ioctl_slave++;
        if ((unsigned long)arg > 0x7Fu) {
            rc = fail_errno(EINVAL);
        } else {
            e->addr = (uint16_t)(unsigned long)arg;
            rc = 0;
        }
        break;
    case I2C_TENBIT:
        rc = (unsigned long)arg != 0 ? fail_errno(EINVAL) : 0;
        break;
    case I2C_PEC:
    case I2C_RETRIES:
    case I2C_TIMEOUT:
        rc = 0;
        break;
    case I2C_RDWR:
        rc = do_rdwr(e, arg);
        break;
    case I2C_SMBUS:
        rc = do_smbus(e, arg);
        break;
    default:
        rc = fail_errno(ENOTTY);
    }
    pthread_mutex_unlock(&g.lock);
    return rc;
}

static ssize_t plain(emu_fd *e, void *buf, size_t len, int rd)
{
    emu_msg m = {(uint8_t)e->addr, rd, buf, len, 0};
    int rc;
    if (rd) {
        g.reads++;
    } else {
        g.writes++;
    }
    if (!(g.funcs & I2C_FUNC_I2C)) {
        return fail_errno(EOPNOTSUPP);
    }
    if (len > 8192) {
        return fail_errno(EINVAL);
    }
    rc = xfer(&m, 1);
    return rc < 0 ? fail_errno(-rc) : (ssize_t)m.done;
}

ssize_t read(int fd, void *buf, size_t len)
{
    emu_fd *e;
    ssize_t rc;
    resolve();
    pthread_mutex_lock(&g.lock);
    e = find_fd(fd);
    if (e == NULL) {
        pthread_mutex_unlock(&g.lock);
        return real_read(fd, buf, len);
    }
    rc = plain(e, buf, len, 1);
    pthread_mutex_unlock(&g.lock);
    return rc;
}

ssize_t write(int fd, const void *buf, size_t len)
{
    emu_fd *e;
    ssize_t rc;
    resolve();
    pthread_mutex_lock(&g.lock);
    e = find_fd(fd);
    if (e == NULL) {
        pthread_mutex_unlock(&g.lock);
        return real_write(fd, buf, len);
    }
    /* The bus only reads from a write's buffer. */
    rc = plain(e, (void *)(uintptr_t)buf, len, 0);
    pthread_mutex_unlock(&g.lock);
    return rc;
}
