/* SPDX-License-Identifier: MIT */
#define _GNU_SOURCE
#include "serial_out.h"

#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/stat.h>
#include <termios.h>
#include <unistd.h>

static int fail(char *err, size_t err_size, const char *what, const char *path)
{
    snprintf(err, err_size, "%s %s: %s", what, path, strerror(errno));
    return -1;
}

static speed_t baud_constant(unsigned baud)
{
    static const struct {
        unsigned baud;
        speed_t speed;
    } table[] = {{9600, B9600},       {19200, B19200},    {38400, B38400},     {57600, B57600},
                 {115200, B115200},   {230400, B230400},  {460800, B460800},   {500000, B500000},
                 {576000, B576000},   {921600, B921600},  {1000000, B1000000}, {1500000, B1500000},
                 {2000000, B2000000}, {3000000, B3000000}};
    for (size_t i = 0; i < sizeof table / sizeof table[0]; i++) {
        if (table[i].baud == baud) {
            return table[i].speed;
        }
    }
    return (speed_t)0;
}

static int set_raw(int fd, speed_t speed)
{
    struct termios t;
    if (tcgetattr(fd, &t) != 0) {
        return -1;
    }
    cfmakeraw(&t);
    t.c_cflag |= CLOCAL | CREAD;
    t.c_cflag &= ~(tcflag_t)(CSTOPB | PARENB | CRTSCTS);
    if (speed != (speed_t)0 && (cfsetispeed(&t, speed) != 0 || cfsetospeed(&t, speed) != 0)) {
        return -1;
    }
    return tcsetattr(fd, TCSANOW, &t);
}

static void out_init(qimu_out *out)
{
    memset(out, 0, sizeof *out);
    out->fd = -1;
    out->pty_slave = -1;
    out->wake_fd = -1;
    out->old_flags = -1;
}

/* A name that can only mean a device: one in /dev (after resolving its directory), or a
 * serial port's name ("ttyUSB0", "cu.usbserial") given without its directory. */
static int names_a_device(const char *path)
{
    const char *slash = strrchr(path, '/');
    const char *base = slash != NULL ? slash + 1 : path;
    if (slash == NULL && (strncmp(base, "tty", 3) == 0 || strncmp(base, "cu.", 3) == 0)) {
        return 1;
    }
    char dir[PATH_MAX], real[PATH_MAX];
    if (slash == NULL) {
        snprintf(dir, sizeof dir, ".");
    } else {
        size_t n = slash == path ? 1 : (size_t)(slash - path);
        snprintf(dir, sizeof dir, "%.*s", (int)(n < sizeof dir ? n : sizeof dir - 1), path);
    }
    if (realpath(dir, real) == NULL) {
        return 0;
    }
    return strcmp(real, "/dev") == 0 || strncmp(real, "/dev/", 5) == 0;
}

int qimu_out_open(qimu_out *out, const char *path, unsigned baud, int allow_file, char *err,
                  size_t err_size)
{
    out_init(out);
    if (strcmp(path, "-") == 0) {
        out->fd = STDOUT_FILENO;
        return 0;
    }
    /* Never O_CREAT first: a mistyped device name must not become a regular file. */
    out->fd = open(path, O_WRONLY | O_NOCTTY | O_CLOEXEC);
    if (out->fd < 0 && errno == ENOENT) {
        if (!allow_file || names_a_device(path)) {
            snprintf(err, err_size, "no such device %s (a serial device, pty:LINK or -%s)", path,
                     allow_file ? "; files are not created in /dev" : "");
            return -1;
        }
        out->fd = open(path, O_WRONLY | O_CREAT | O_EXCL | O_NOCTTY | O_CLOEXEC, 0644);
    }
    if (out->fd < 0) {
        return fail(err, err_size, "cannot open", path);
    }
    struct stat sb;
    if (fstat(out->fd, &sb) != 0) {
        int e = errno;
        close(out->fd);
        errno = e;
        return fail(err, err_size, "cannot open", path);
    }
    int is_file = S_ISREG(sb.st_mode);
    if ((is_file && !allow_file) || !(is_file || S_ISCHR(sb.st_mode) || S_ISFIFO(sb.st_mode))) {
        close(out->fd);
        snprintf(err, err_size, "%s is %s, not a serial device (a serial device, pty:LINK or -)",
                 path, is_file ? "a regular file" : "neither a device nor a FIFO");
        return -1;
    }
    if (is_file && ftruncate(out->fd, 0) != 0) {
        int e = errno;
        close(out->fd);
        errno = e;
        return fail(err, err_size, "cannot truncate", path);
    }
    if (isatty(out->fd)) {
        speed_t speed = baud_constant(baud);
        if (speed == (speed_t)0) {
            close(out->fd);
            snprintf(err, err_size, "unsupported baud rate %u", baud);
            return -1;
        }
        if (set_raw(out->fd, speed) != 0) {
            int e = errno;
            close(out->fd);
            errno = e;
            return fail(err, err_size, "cannot configure", path);
        }
    }
    return 0;
}

int qimu_out_open_pty(qimu_out *out, const char *link, char *err, size_t err_size)
{
    out_init(out);
    out->fd = posix_openpt(O_RDWR | O_NOCTTY | O_CLOEXEC);
    if (out->fd < 0 || grantpt(out->fd) != 0 || unlockpt(out->fd) != 0) {
        return fail(err, err_size, "cannot create a pty for", link);
    }
    const char *slave = ptsname(out->fd);
    if (slave == NULL) {
        return fail(err, err_size, "no pty name for", link);
    }
    /* Keep a slave descriptor of our own, raw: the line settings hold from the first byte, and
     * bytes written before the reader opens wait in the slave's input queue. */
    out->pty_slave = open(slave, O_RDWR | O_NOCTTY | O_CLOEXEC);
    if (out->pty_slave < 0 || set_raw(out->pty_slave, (speed_t)0) != 0) {
        return fail(err, err_size, "cannot configure", slave);
    }
    (void)unlink(link);
    if (symlink(slave, link) != 0) {
        return fail(err, err_size, "cannot create the link", link);
    }
    snprintf(out->link, sizeof out->link, "%s", link);
    return 0;
}

int qimu_out_nonblocking(qimu_out *out, int wake_fd)
{
    int flags = fcntl(out->fd, F_GETFL);
    if (flags < 0) {
        return -1;
    }
    if (out->old_flags < 0) {
        out->old_flags = flags;
    }
    if (fcntl(out->fd, F_SETFL, flags | O_NONBLOCK) != 0) {
        return -1;
    }
    out->wake_fd = wake_fd;
    return 0;
}

static int woken(const qimu_out *out)
{
    struct pollfd p = {out->wake_fd, POLLIN, 0};
    return out->wake_fd >= 0 && poll(&p, 1, 0) > 0 && (p.revents & POLLIN) != 0;
}

int qimu_out_write(const qimu_out *out, const uint8_t *data, size_t n)
{
    while (n > 0) {
        ssize_t w = write(out->fd, data, n);
        if (w >= 0) {
            data += w;
            n -= (size_t)w;
            continue;
        }
        if (errno == EINTR && !woken(out)) {
            continue;
        }
        if ((errno == EAGAIN || errno == EWOULDBLOCK) && out->wake_fd >= 0) {
            /* Full: wait for room, or for the wake-up; a wake-up ends the write. */
            struct pollfd p[2] = {{out->fd, POLLOUT, 0}, {out->wake_fd, POLLIN, 0}};
            if (poll(p, 2, -1) < 0 && errno != EINTR) {
                return -1;
            }
            if (woken(out)) {
                errno = EINTR;
                return -1;
            }
            continue;
        }
        return -1; /* EINTR here: woken */
    }
    return 0;
}

int qimu_out_drain(const qimu_out *out, int timeout_ms)
{
    if (out->pty_slave < 0) {
        return 0;
    }
    /* Bytes still on their way from the master to the slave's queue are not counted yet: take
     * two empty looks in a row as drained. */
    int empty = 0;
    for (int waited = 0; waited <= timeout_ms; waited += 5) {
        int queued = 0;
        if (ioctl(out->pty_slave, FIONREAD, &queued) != 0) {
            return 0;
        }
        empty = queued == 0 ? empty + 1 : 0;
        if (empty == 2) {
            return 1;
        }
        (void)poll(NULL, 0, 5);
    }
    return 0;
}

void qimu_out_close(qimu_out *out)
{
    if (out->link[0] != '\0') {
        (void)unlink(out->link);
    }
    if (out->pty_slave >= 0) {
        close(out->pty_slave);
    }
    if (out->old_flags >= 0 && out->fd >= 0) {
        (void)fcntl(out->fd, F_SETFL, out->old_flags); /* stdout is shared with the caller */
    }
    if (out->fd > STDERR_FILENO) {
        close(out->fd);
    }
    out->fd = -1;
    out->pty_slave = -1;
    out->old_flags = -1;
    out->link[0] = '\0';
}

void qimu_pacer_init(qimu_pacer *p, double rate_hz)
{
    p->period_ns = (long)(1e9 / rate_hz + 0.5);
    clock_gettime(CLOCK_MONOTONIC, &p->next);
}

void qimu_pacer_wait(qimu_pacer *p)
{
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &p->next, NULL) == EINTR) {
    }
    p->next.tv_nsec += p->period_ns;
    while (p->next.tv_nsec >= 1000000000L) {
        p->next.tv_nsec -= 1000000000L;
        p->next.tv_sec++;
    }
}
