/* SPDX-License-Identifier: MIT */
/*
 * libqimu_gpioemu.so: an LD_PRELOAD library that makes one GPIO character device
 * /dev/gpiochipN appear, for the tests of qimud's data-ready path through the real libgpiod
 * (1.6, the v1 uAPI, and 2.x, the v2 uAPI). A requested line gets rising edges at a fixed
 * rate, stamped with CLOCK_MONOTONIC like the kernel's, and can be made to stop toggling for a
 * while. Load it after the i2c-dev emulator:
 *
 *     LD_PRELOAD="libqimu_i2cemu.so libqimu_gpioemu.so" QIMU_GPIOEMU_CHIP=9 qimud ...
 *
 * What libgpiod checks of a chip is answered as the kernel would: lstat/stat give a character
 * device, its sysfs entries (/sys/dev/char/M:N/subsystem -> /sys/bus/gpio for 2.x,
 * /sys/bus/gpio/devices/gpiochipN/dev for 1.6) resolve; the chip and line info ioctls answer;
 * a line request (GPIO_GET_LINEEVENT_IOCTL, GPIO_V2_GET_LINE_IOCTL) returns one end of a
 * SOCK_SEQPACKET pair on which a thread sends one event struct per edge.
 *
 * Environment:
 *   QIMU_GPIOEMU_CHIP     N of /dev/gpiochipN (required)
 *   QIMU_GPIOEMU_RATE_HZ  edges per second, or `part`: an edge for each data-ready pulse of
 *                         the INT pin of the part emulated by libqimu_i2cemu.so in real time
 *                         (qimu_i2cemu_int_pulses(), looked at every 200 us), so that the line
 *                         stops when the part stops sampling                default 100
 *   QIMU_GPIOEMU_STALL    "AFTER:MS": after AFTER edges, none for MS milliseconds
 *   QIMU_GPIOEMU_EDGES    file: the timestamp [ns] of every edge, one per line (written
 *                         before the edge is sent)
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <errno.h>
#include <fcntl.h>
#include <linux/gpio.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/eventfd.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <time.h>
#include <unistd.h>

#define GPIOEMU_MAJOR 254u
#define GPIOEMU_LINES 32u

static struct {
    pthread_once_t once;
    int chip;          /* N, or -1 when not configured */
    char dev[64];      /* /dev/gpiochipN */
    char sysfs_v1[96]; /* /sys/bus/gpio/devices/gpiochipN/dev */
    char sysfs_v2[96]; /* /sys/dev/char/M:N/subsystem */
    int chip_fd;
    double rate_hz;
    uint64_t (*int_pulses)(void); /* RATE_HZ=part: the i2c-dev emulator's INT pin */
    long stall_after, stall_ms;
    FILE *edges;
    pthread_t thread;
    int running;
    int tx; /* our end of the event socket pair */
    int v2; /* which event struct the requester reads */
    uint32_t offset;
} g = {.once = PTHREAD_ONCE_INIT, .chip = -1};

static void setup(void)
{
    const char *v = getenv("QIMU_GPIOEMU_CHIP");
    g.chip_fd = -1;
    g.tx = -1;
    if (v == NULL) {
        return;
    }
    g.chip = atoi(v);
    snprintf(g.dev, sizeof g.dev, "/dev/gpiochip%d", g.chip);
    snprintf(g.sysfs_v1, sizeof g.sysfs_v1, "/sys/bus/gpio/devices/gpiochip%d/dev", g.chip);
    snprintf(g.sysfs_v2, sizeof g.sysfs_v2, "/sys/dev/char/%u:%d/subsystem", GPIOEMU_MAJOR, g.chip);
    v = getenv("QIMU_GPIOEMU_RATE_HZ");
    g.rate_hz = v != NULL ? atof(v) : 100.0;
    if (v != NULL && strcmp(v, "part") == 0) {
        g.int_pulses = (uint64_t(*)(void))dlsym(RTLD_DEFAULT, "qimu_i2cemu_int_pulses");
        if (g.int_pulses == NULL) {
            fprintf(stderr, "qimu-gpioemu: QIMU_GPIOEMU_RATE_HZ=part needs libqimu_i2cemu.so\n");
            exit(2);
        }
    }
    v = getenv("QIMU_GPIOEMU_STALL");
    g.stall_after = -1;
    if (v != NULL && strchr(v, ':') != NULL) {
        g.stall_after = atol(v);
        g.stall_ms = atol(strchr(v, ':') + 1);
    }
    v = getenv("QIMU_GPIOEMU_EDGES");
    if (v != NULL) {
        g.edges = fopen(v, "w");
    }
}

static int ours(const char *path)
{
    pthread_once(&g.once, setup);
    return g.chip >= 0 && path != NULL;
}

static void add_ns(struct timespec *t, long ns)
{
    t->tv_nsec += ns;
    while (t->tv_nsec >= 1000000000L) {
        t->tv_nsec -= 1000000000L;
        t->tv_sec++;
    }
}

/* Until the next edge is due: the next period, or the next pulse of the part's INT pin. */
static void wait_edge(struct timespec *next, uint32_t seq, long period_ns, uint64_t *pulses)
{
    if (g.int_pulses != NULL) {
        struct timespec poll = {0, 200000L};
        while (g.running && g.int_pulses() <= *pulses) {
            nanosleep(&poll, NULL);
        }
        ++*pulses;
        return;
    }
    add_ns(next, period_ns);
    if (g.stall_after >= 0 && seq == (uint32_t)g.stall_after + 1) {
        add_ns(next, g.stall_ms * 1000000L);
    }
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, next, NULL) == EINTR) {
    }
}

static void *edge_thread(void *arg)
{
    (void)arg;
    struct timespec next;
    clock_gettime(CLOCK_MONOTONIC, &next);
    long period_ns = g.int_pulses != NULL ? 0 : (long)(1e9 / g.rate_hz);
    uint64_t pulses = g.int_pulses != NULL ? g.int_pulses() : 0;
    for (uint32_t seq = 1; g.running; seq++) {
        wait_edge(&next, seq, period_ns, &pulses);
        if (!g.running) {
            break;
        }
        struct timespec now;
        clock_gettime(CLOCK_MONOTONIC, &now);
        uint64_t ts = (uint64_t)now.tv_sec * 1000000000u + (uint64_t)now.tv_nsec;
        if (g.edges != NULL) { /* before the edge is seen: the reader may exit at once */
            fprintf(g.edges, "%llu\n", (unsigned long long)ts);
            fflush(g.edges);
        }
        ssize_t n;
        if (g.v2) {
            struct gpio_v2_line_event e;
            memset(&e, 0, sizeof e);
            e.timestamp_ns = ts;
            e.id = GPIO_V2_LINE_EVENT_RISING_EDGE;
            e.offset = g.offset;
            e.seqno = seq;
            e.line_seqno = seq;
            n = send(g.tx, &e, sizeof e, MSG_NOSIGNAL);
        } else {
            struct gpioevent_data e;
            memset(&e, 0, sizeof e);
            e.timestamp = ts;
            e.id = GPIOEVENT_EVENT_RISING_EDGE;
            n = send(g.tx, &e, sizeof e, MSG_NOSIGNAL);
        }
        if (n < 0) {
            break; /* the request was released */
        }
    }
    close(g.tx);
    g.tx = -1;
    g.running = 0;
    return NULL;
}

/* A line request: the requester reads events from the other end of a packet socket pair. */
static int request(int v2, uint32_t offset)
{
    int sv[2];
    if (g.running || offset >= GPIOEMU_LINES) {
        errno = EBUSY;
        return -1;
    }
    if (socketpair(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0, sv) != 0) {
        return -1;
    }
    g.tx = sv[0];
    g.v2 = v2;
    g.offset = offset;
    g.running = 1;
    if (pthread_create(&g.thread, NULL, edge_thread, NULL) != 0) {
        return -1;
    }
    pthread_detach(g.thread);
    return sv[1];
}

static int chip_ioctl(unsigned long req, void *arg)
{
    if (req == GPIO_GET_CHIPINFO_IOCTL) {
        struct gpiochip_info *i = arg;
        memset(i, 0, sizeof *i);
        snprintf(i->name, sizeof i->name, "gpiochip%d", g.chip);
        snprintf(i->label, sizeof i->label, "qimu-gpioemu");
        i->lines = GPIOEMU_LINES;
        return 0;
    }
    if (req == GPIO_GET_LINEINFO_IOCTL) {
        struct gpioline_info *i = arg;
        uint32_t off = i->line_offset;
        memset(i, 0, sizeof *i);
        i->line_offset = off;
        return 0;
    }
    if (req == GPIO_V2_GET_LINEINFO_IOCTL) {
        struct gpio_v2_line_info *i = arg;
        uint32_t off = i->offset;
        memset(i, 0, sizeof *i);
        i->offset = off;
        return 0;
    }
    if (req == GPIO_GET_LINEEVENT_IOCTL) {
        struct gpioevent_request *r = arg;
        if (!(r->eventflags & GPIOEVENT_REQUEST_RISING_EDGE)) {
            errno = EINVAL;
            return -1;
        }
        r->fd = request(0, r->lineoffset);
        return r->fd < 0 ? -1 : 0;
    }
    if (req == GPIO_V2_GET_LINE_IOCTL) {
        struct gpio_v2_line_request *r = arg;
        if (r->num_lines != 1 || !(r->config.flags & GPIO_V2_LINE_FLAG_EDGE_RISING)) {
            errno = EINVAL;
            return -1;
        }
        r->fd = request(1, r->offsets[0]);
        return r->fd < 0 ? -1 : 0;
    }
    errno = ENOTTY;
    return -1;
}

int ioctl(int fd, unsigned long req, ...)
{
    static int (*next)(int, unsigned long, ...);
    if (next == NULL) {
        next = (int (*)(int, unsigned long, ...))dlsym(RTLD_NEXT, "ioctl");
    }
    va_list ap;
    va_start(ap, req);
    void *arg = va_arg(ap, void *);
    va_end(ap);
    if (ours("") && fd >= 0 && fd == g.chip_fd) {
        return chip_ioctl(req, arg);
    }
    return next(fd, req, arg);
}

static int sysfs_dev_file(void)
{
    int fd = memfd_create("gpiochip-dev", MFD_CLOEXEC);
    char text[32];
    int n = snprintf(text, sizeof text, "%u:%d\n", GPIOEMU_MAJOR, g.chip);
    if (fd >= 0 && (write(fd, text, (size_t)n) != n || lseek(fd, 0, SEEK_SET) != 0)) {
        close(fd);
        return -1;
    }
    return fd;
}

int open(const char *path, int flags, ...)
{
    static int (*next)(const char *, int, ...);
    if (next == NULL) {
        next = (int (*)(const char *, int, ...))dlsym(RTLD_NEXT, "open");
    }
    va_list ap;
    va_start(ap, flags);
    int mode = (flags & (O_CREAT | O_TMPFILE)) ? va_arg(ap, int) : 0;
    va_end(ap);
    if (ours(path) && strcmp(path, g.dev) == 0) {
        g.chip_fd = eventfd(0, EFD_CLOEXEC);
        return g.chip_fd;
    }
    if (ours(path) && strcmp(path, g.sysfs_v1) == 0) {
        return sysfs_dev_file();
    }
    return next(path, flags, mode);
}

int close(int fd)
{
    static int (*next)(int);
    if (next == NULL) {
        next = (int (*)(int))dlsym(RTLD_NEXT, "close");
    }
    if (g.chip >= 0 && fd == g.chip_fd) {
        g.chip_fd = -1;
    }
    return next(fd);
}

static void chr_stat(struct stat *st)
{
    memset(st, 0, sizeof *st);
    st->st_mode = S_IFCHR | 0660;
    st->st_rdev = makedev(GPIOEMU_MAJOR, (unsigned)g.chip);
}

int lstat(const char *path, struct stat *st)
{
    static int (*next)(const char *, struct stat *);
    if (next == NULL) {
        next = (int (*)(const char *, struct stat *))dlsym(RTLD_NEXT, "lstat");
    }
    if (ours(path) && strcmp(path, g.dev) == 0) {
        chr_stat(st);
        return 0;
    }
    return next(path, st);
}

int stat(const char *path, struct stat *st)
{
    static int (*next)(const char *, struct stat *);
    if (next == NULL) {
        next = (int (*)(const char *, struct stat *))dlsym(RTLD_NEXT, "stat");
    }
    if (ours(path) && strcmp(path, g.dev) == 0) {
        chr_stat(st);
        return 0;
    }
    return next(path, st);
}

int access(const char *path, int mode)
{
    static int (*next)(const char *, int);
    if (next == NULL) {
        next = (int (*)(const char *, int))dlsym(RTLD_NEXT, "access");
    }
    if (ours(path) && strcmp(path, g.sysfs_v1) == 0) {
        return 0;
    }
    return next(path, mode);
}

char *realpath(const char *path, char *resolved)
{
    static char *(*next)(const char *, char *);
    if (next == NULL) {
        next = (char *(*)(const char *, char *))dlsym(RTLD_NEXT, "realpath");
    }
    const char *answer = NULL;
    if (ours(path) && strcmp(path, g.sysfs_v2) == 0) {
        answer = "/sys/bus/gpio";
    } else if (ours(path) && strcmp(path, g.dev) == 0) {
        answer = g.dev;
    }
    if (answer != NULL) {
        return resolved != NULL ? strcpy(resolved, answer) : strdup(answer);
    }
    return next(path, resolved);
}
