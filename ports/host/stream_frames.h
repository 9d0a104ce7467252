/* SPDX-License-Identifier: MIT */
/**
 * @file stream_frames.h
 * @brief The orientation stream of a host program (docs/wire-protocol.md): an output
 *        (serial_out.h) plus a frame encoder, and the frames built from filter results.
 */
#ifndef QIMU_PORTS_HOST_STREAM_FRAMES_H
#define QIMU_PORTS_HOST_STREAM_FRAMES_H

#include <stddef.h>
#include <stdint.h>

#include "qimu/conventions.h"
#include "qimu/types.h"
#include "qimu/wire.h"
#include "serial_out.h"

/** An open stream. Members are private. */
typedef struct {
    qimu_out out;
    qimu_wire_encoder enc;
    uint32_t write_errors;    /**< frames that could not be written */
    int mag_used;             /**< the last magnetometer sample given was applied */
    uint32_t internals_every; /**< an internals frame with every this many orientation frames
                                   (0: none) */
    uint32_t internals_count; /**< orientation frames since the last internals frame */
    qimu_vec3_f32 last_mag;   /**< the last magnetometer sample given (have_mag) */
    int have_mag;
} qimu_stream;

/** Internals frames are sent at most this often [Hz] (docs/wire-protocol.md, "Bandwidth"). */
#define QIMU_STREAM_INTERNALS_MAX_HZ 25.0

/**
 * @brief Open PORT: "pty:LINK" makes a pseudo-terminal with the symlink LINK, "-" is stdout,
 *        anything else an existing serial device (raw 8N1 at baud) or FIFO, or with allow_file
 *        a regular file (qimu_out_open(): never one created in /dev).
 * @return 0, or -1 with a one-line reason in err
 */
int qimu_stream_open(qimu_stream *st, const char *port, unsigned baud, int allow_file, char *err,
                     size_t err_size);

/** @brief Write one encoded frame (n == 0: an encoder error). @return 0, or -1 with errno */
int qimu_stream_send(qimu_stream *st, const uint8_t *frame, size_t n);

/** @brief QIMU_CF_FLAG_* to QIMU_WIRE_OFLAG_* (all but MAG_USED, which needs the history). */
uint16_t qimu_stream_wire_flags(unsigned cf_flags);

/**
 * @brief The orientation flags of one filter update, MAG_USED included, and the MAG_USED state
 *        carried to the next update.
 *
 * MAG_USED means the heading is referenced to the magnetometer: the last magnetometer sample
 * given to the filter was applied, neither rejected as disturbed (MAG_REJECTED) nor skipped as
 * invalid (BAD_MAG). An update with a sample decides it; an update without one (a magnetometer
 * slower than the gyro) keeps the last verdict, as the filter keeps MAG_REJECTED. Without any
 * magnetometer sample (6D, or none yet) it is clear. The same for the float and the
 * fixed-point filter: both report these cf flags.
 * @param mag_given 1 when this update was given a magnetometer sample
 */
uint16_t qimu_stream_orientation_flags(qimu_stream *st, unsigned cf_flags, int mag_given);

/** @brief A value in SI to a 16-bit raw count at scale SI per LSB, rounded, saturated. */
int16_t qimu_stream_to_lsb(double v, double scale);

/** @brief Device info frame. @return 0, or -1 with errno */
int qimu_stream_device_info(qimu_stream *st, uint32_t t_us, double rate_hz, qimu_earth_frame frame,
                            uint8_t core, const char *sensor);

/**
 * @brief Orientation frame of q (sensor -> earth) with the filter's flags
 *        (qimu_stream_orientation_flags(); mag_given: this update had a magnetometer sample).
 */
int qimu_stream_orientation(qimu_stream *st, uint32_t t_us, qimu_quat_f32 q, unsigned cf_flags,
                            int mag_given);

/** @brief Raw frame. */
int qimu_stream_raw(qimu_stream *st, uint32_t t_us, const qimu_wire_raw *raw);

/** @brief Status frame; the bias goes in as rad/s and is sent as urad/s. */
int qimu_stream_status(qimu_stream *st, uint32_t t_us, qimu_vec3_f32 bias_rad_s,
                       qimu_wire_status *s);

/**
 * @brief Send filter internals frames with every N-th orientation frame, N = ceil(sample_rate_hz
 *        / QIMU_STREAM_INTERNALS_MAX_HZ) (every frame up to 25 Hz, every 4th at 100 Hz, every
 *        40th at 1 kHz); a rate that is not positive and finite sends none (the default).
 */
void qimu_stream_set_internals_rate(qimu_stream *st, double sample_rate_hz);

/**
 * @brief Call once per orientation frame sent: 1 when an internals frame is due with it (the
 *        first orientation frame, then every N-th), else 0.
 */
int qimu_stream_internals_due(qimu_stream *st);

/**
 * @brief The magnetometer sample for the heading innovation of an internals frame: this
 *        update's (mag_ut, remembered), or without one the last one given, as MAG_USED holds
 *        the last verdict (a magnetometer slower than the gyro); NULL before any (6D). Call
 *        it once per update.
 */
const qimu_vec3_f32 *qimu_stream_heading_mag(qimu_stream *st, const qimu_vec3_f32 *mag_ut);

/** @brief Filter internals frame (qimu_filter_run_internals() fills m). */
int qimu_stream_internals(qimu_stream *st, uint32_t t_us, const qimu_wire_internals *m);

/** @brief Wait for a pty reader to take everything (up to timeout_ms), then close. */
void qimu_stream_close(qimu_stream *st, int timeout_ms);

#endif /* QIMU_PORTS_HOST_STREAM_FRAMES_H */
