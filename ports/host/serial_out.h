/* SPDX-License-Identifier: MIT */
/**
 * @file serial_out.h
 * @brief POSIX output for the orientation stream: a serial device, a pseudo-terminal or a file,
 *        and a pacer for real-time sending. Used by the host programs that stream frames.
 */
#ifndef QIMU_PORTS_HOST_SERIAL_OUT_H
#define QIMU_PORTS_HOST_SERIAL_OUT_H

#include <stddef.h>
#include <stdint.h>
#include <time.h>

/** An open output. Members are private; close with qimu_out_close(). */
typedef struct {
    int fd;         /**< where frames are written */
    int pty_slave;  /**< our own descriptor of the pty's slave (pty mode), or -1 */
    char link[512]; /**< the symlink made in pty mode (removed on close), or "" */
    int wake_fd;    /**< see qimu_out_nonblocking(), or -1 */
    int old_flags;  /**< the file status flags before qimu_out_nonblocking(), or -1 */
} qimu_out;

/**
 * @brief Open PATH for writing: "-" for stdout; an existing character device (a tty is set to
 *        raw 8N1 at baud, B<baud> must exist) or FIFO; with allow_file also a regular file
 *        (truncated, or created). A missing name in /dev, or a missing name like "ttyUSB0", is
 *        an error, never a new file: a device was meant.
 * @param[out] err one-line reason on failure
 * @return 0, or -1 with err filled
 */
int qimu_out_open(qimu_out *out, const char *path, unsigned baud, int allow_file, char *err,
                  size_t err_size);

/**
 * @brief Create a pseudo-terminal pair, set it raw, and make LINK a symlink to its slave, so that a
 *        reader opens LINK like a serial device. Frames are written to the master side.
 * @return 0, or -1 with err filled
 */
int qimu_out_open_pty(qimu_out *out, const char *link, char *err, size_t err_size);

/**
 * @brief Switch the output to non-blocking writes (the old flags come back on close).
 *        wake_fd < 0: a write to a full output fails at once with EAGAIN (the caller drops the
 *        frame). wake_fd >= 0: a write to a full output waits in poll() until the output takes
 *        bytes or wake_fd is readable (a pipe that a signal handler writes to); then it fails
 *        with EINTR, so that a reader that never reads cannot hold the program.
 * @return 0, or -1 with errno
 */
int qimu_out_nonblocking(qimu_out *out, int wake_fd);

/**
 * @brief Write all n bytes, retrying short writes; EINTR is retried unless wake_fd is readable
 *        (qimu_out_nonblocking()). @return 0, or -1 with errno
 */
int qimu_out_write(const qimu_out *out, const uint8_t *data, size_t n);

/**
 * @brief In pty mode, wait until the reader has taken every byte written (or timeout_ms passes).
 * @return 1 when everything was read, 0 on timeout or when not in pty mode
 */
int qimu_out_drain(const qimu_out *out, int timeout_ms);

/** @brief Close; in pty mode this is the "unplug": the reader sees the device vanish. */
void qimu_out_close(qimu_out *out);

/** Real-time pacing on CLOCK_MONOTONIC with absolute deadlines (no drift from late wake-ups). */
typedef struct {
    struct timespec next;
    long period_ns;
} qimu_pacer;

/** @brief Start pacing at rate_hz (> 0); the first tick is now. */
void qimu_pacer_init(qimu_pacer *p, double rate_hz);

/** @brief Sleep until the next tick (returns at once when late), then advance by one period. */
void qimu_pacer_wait(qimu_pacer *p);

#endif /* QIMU_PORTS_HOST_SERIAL_OUT_H */
