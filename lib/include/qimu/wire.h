/* SPDX-License-Identifier: MIT */
/**
 * @file wire.h
 * @brief The orientation stream: frame encoder and streaming decoder (docs/wire-protocol.md).
 *
 * A frame on the wire is COBS(header | body | CRC-32C) followed by one 0x00 delimiter.
 * All multi-byte fields are little-endian. The header is
 *
 *     version u8 | type u8 | seq u16 | timestamp_us u32
 *
 * and the CRC-32C (Castagnoli, reflected, init and final xor 0xFFFFFFFF) covers header and body.
 * The decoded frame (header + body + CRC) is at most QIMU_WIRE_MAX_PAYLOAD bytes, so COBS adds
 * exactly one byte and a frame is at most QIMU_WIRE_MAX_FRAME bytes on the wire.
 *
 * This module knows no filter: a quaternion travels as Q2.30 (see conventions.h), produced by
 * whichever estimator the caller runs. All memory is the caller's; nothing here allocates,
 * prints or keeps global state.
 */
#ifndef QIMU_WIRE_H
#define QIMU_WIRE_H

#include <stddef.h>
#include <stdint.h>

#include "qimu/types.h"

#ifdef __cplusplus
extern "C" {
#endif

/* --- Protocol constants (a test checks that host_tools/src/qimu/wire.py agrees) ------------ */

#define QIMU_WIRE_VERSION            1u    /**< protocol version in every header */
#define QIMU_WIRE_DELIMITER          0x00u /**< ends every frame; never appears inside one */
#define QIMU_WIRE_HEADER_SIZE        8u    /**< version, type, seq, timestamp_us */
#define QIMU_WIRE_CRC_SIZE           4u    /**< CRC-32C after the body */
#define QIMU_WIRE_MAX_PAYLOAD        254u  /**< header + body + CRC, decoded, at most */
#define QIMU_WIRE_MAX_BODY           242u  /**< MAX_PAYLOAD - HEADER_SIZE - CRC_SIZE */
#define QIMU_WIRE_MAX_FRAME          256u  /**< on the wire: COBS (MAX_PAYLOAD + 1) + delimiter */
#define QIMU_WIRE_CRC_INIT           0xFFFFFFFFu /**< CRC-32C initial value */
#define QIMU_WIRE_CRC_POLY_REFLECTED 0x82F63B78u /**< CRC-32C polynomial 0x1EDC6F41, reflected */
#define QIMU_WIRE_CRC_XOROUT         0xFFFFFFFFu /**< CRC-32C final xor */
#define QIMU_WIRE_CRC_CHECK          0xE3069283u /**< CRC-32C of the ASCII bytes "123456789" */

/** Message types. A receiver reports and skips a type it does not know. */
#define QIMU_WIRE_TYPE_ORIENTATION 0x01u
#define QIMU_WIRE_TYPE_RAW         0x02u
#define QIMU_WIRE_TYPE_STATUS      0x03u
#define QIMU_WIRE_TYPE_DEVICE_INFO 0x04u
#define QIMU_WIRE_TYPE_INTERNALS   0x05u

/** Body sizes of version 1. A longer body is accepted and its tail ignored (later additions). */
#define QIMU_WIRE_ORIENTATION_BODY_SIZE 18u
#define QIMU_WIRE_RAW_BODY_SIZE         32u
#define QIMU_WIRE_STATUS_BODY_SIZE      36u
#define QIMU_WIRE_DEVICE_INFO_BODY_SIZE 28u
#define QIMU_WIRE_INTERNALS_BODY_SIZE   46u

/** Frame sizes on the wire (COBS overhead byte and delimiter included), for buffer sizing. */
#define QIMU_WIRE_FRAME_SIZE(body_size)                                                            \
    ((body_size) + QIMU_WIRE_HEADER_SIZE + QIMU_WIRE_CRC_SIZE + 2u)
#define QIMU_WIRE_ORIENTATION_FRAME_SIZE QIMU_WIRE_FRAME_SIZE(QIMU_WIRE_ORIENTATION_BODY_SIZE)
#define QIMU_WIRE_RAW_FRAME_SIZE         QIMU_WIRE_FRAME_SIZE(QIMU_WIRE_RAW_BODY_SIZE)
#define QIMU_WIRE_STATUS_FRAME_SIZE      QIMU_WIRE_FRAME_SIZE(QIMU_WIRE_STATUS_BODY_SIZE)
#define QIMU_WIRE_DEVICE_INFO_FRAME_SIZE QIMU_WIRE_FRAME_SIZE(QIMU_WIRE_DEVICE_INFO_BODY_SIZE)
#define QIMU_WIRE_INTERNALS_FRAME_SIZE   QIMU_WIRE_FRAME_SIZE(QIMU_WIRE_INTERNALS_BODY_SIZE)

/** Orientation flags (bit numbers of qimu_wire_orientation.flags). Unused bits are zero. */
#define QIMU_WIRE_OFLAG_INITIALISING   (1u << 0) /**< estimate still converging */
#define QIMU_WIRE_OFLAG_ACCEL_REJECTED (1u << 1) /**< accel correction skipped this sample */
#define QIMU_WIRE_OFLAG_MAG_REJECTED   (1u << 2) /**< mag correction skipped this sample */
#define QIMU_WIRE_OFLAG_MAG_USED       (1u << 3) /**< heading is magnetometer-referenced */
#define QIMU_WIRE_OFLAG_REST           (1u << 4) /**< sensor detected at rest */
#define QIMU_WIRE_OFLAG_INPUT_INVALID  (1u << 5) /**< a NaN/Inf/zero input was skipped */
#define QIMU_WIRE_OFLAG_GYRO_SATURATED (1u << 6) /**< gyro at full scale this sample */

/** Raw sample flags. */
#define QIMU_WIRE_RFLAG_MAG_VALID (1u << 0) /**< mag holds a new measurement */
#define QIMU_WIRE_RFLAG_SATURATED (1u << 1) /**< some axis read full scale */

/** Filter internals flags (bit numbers of qimu_wire_internals.flags). */
#define QIMU_WIRE_IFLAG_HEADING_VALID (1u << 0) /**< heading innovation is of a mag sample */

/** Estimator kinds in device info. */
#define QIMU_WIRE_CORE_NONE 0u /**< no filter: gyro integration or raw only */
#define QIMU_WIRE_CORE_F32  1u /**< float complementary filter */
#define QIMU_WIRE_CORE_Q30  2u /**< fixed-point complementary filter */

/** Length of the sensor name in device info (NUL-padded ASCII, not necessarily terminated). */
#define QIMU_WIRE_SENSOR_NAME_SIZE 16u

/* --- Messages --------------------------------------------------------------------------- */

/** Header fields of a frame. */
typedef struct {
    uint8_t version;       /**< QIMU_WIRE_VERSION for frames this library sends */
    uint8_t type;          /**< QIMU_WIRE_TYPE_* or a type unknown to this receiver */
    uint16_t seq;          /**< sender's frame counter, +1 per frame of any type, wraps */
    uint32_t timestamp_us; /**< sensor time of the data [us], wraps after 2^32 us */
} qimu_wire_header;

/** Orientation: q maps the sensor frame to the earth frame named in device info. */
typedef struct {
    qimu_quat_q30 q; /**< sensor -> earth, Q2.30, w x y z */
    uint16_t flags;  /**< QIMU_WIRE_OFLAG_* */
} qimu_wire_orientation;

/** Raw sample in sensor LSB; value in SI = raw * scale. Axes in the sensor frame. */
typedef struct {
    int16_t gyro[3];        /**< gyro [LSB] */
    int16_t accel[3];       /**< accelerometer [LSB] */
    int16_t mag[3];         /**< magnetometer [LSB] */
    float gyro_scale_rad_s; /**< [rad/s per LSB] */
    float accel_scale_m_s2; /**< [m/s^2 per LSB] */
    float mag_scale_ut;     /**< [uT per LSB] */
    uint16_t flags;         /**< QIMU_WIRE_RFLAG_* */
} qimu_wire_raw;

/** Status / health, sent at a low rate (e.g. 1 Hz). Counters count since start and wrap. */
typedef struct {
    uint32_t sample_rate_mhz;    /**< measured sample rate [mHz] */
    int32_t gyro_bias_urad_s[3]; /**< current gyro bias estimate, sensor frame [urad/s] */
    uint32_t accel_rejected;     /**< samples whose accel correction was skipped */
    uint32_t mag_rejected;       /**< samples whose mag correction was skipped */
    uint32_t invalid_samples;    /**< samples with NaN/Inf/zero input, skipped */
    uint32_t bus_errors;         /**< sensor bus transactions that failed */
    uint32_t dropped_frames;     /**< frames the sender could not send (output full) */
} qimu_wire_status;

/** Device information, sent at start and on request or at a low rate. */
typedef struct {
    uint32_t library_version;                /**< qimu_version() of the sender */
    uint32_t sample_rate_mhz;                /**< configured sample rate [mHz] */
    uint8_t earth_frame;                     /**< qimu_earth_frame: 0 ENU, 1 NED, 2 NWU */
    uint8_t core;                            /**< QIMU_WIRE_CORE_* */
    char sensor[QIMU_WIRE_SENSOR_NAME_SIZE]; /**< sensor part name, ASCII, NUL-padded */
} qimu_wire_device_info;

/**
 * Filter internals (docs/wire-protocol.md), sent at a modest rate for plotting and debugging:
 * the quantities of qimu_cf_internals_f32 / qimu_cf_internals_q30 in integer units. Values
 * beyond a field's range are saturated.
 */
typedef struct {
    int16_t tilt_innovation_cdeg;    /**< tilt innovation [0.01 deg], 0..9000 */
    int16_t heading_innovation_cdeg; /**< heading innovation [0.01 deg], -18000..18000, east of
                                          north positive; 0 without HEADING_VALID */
    uint32_t accel_reject_ms;        /**< acceleration rejection timer [ms] */
    uint32_t mag_reject_ms;          /**< magnetic rejection timer [ms] */
    uint32_t rest_ms;                /**< rest timer [ms] */
    int32_t rest_gyro_lp_urad_s[3];  /**< rest detector's gyro low-pass, sensor frame [urad/s] */
    uint32_t tilt_gain_u_per_s;      /**< tilt correction gain in use [1e-6 / s] */
    uint32_t heading_gain_u_per_s;   /**< heading correction gain in use [1e-6 / s] */
    int32_t mag_ref_h_nt;            /**< learned field reference, horizontal [nT] */
    int32_t mag_ref_z_nt;            /**< learned field reference, vertical (up) [nT] */
    uint16_t flags;                  /**< QIMU_WIRE_IFLAG_* */
} qimu_wire_internals;

/* --- Encoding --------------------------------------------------------------------------- */

/** Sender state: the sequence counter. Members are private. */
typedef struct {
    uint16_t seq;
} qimu_wire_encoder;

/**
 * @brief CRC-32C of a byte string (the frame check sequence).
 * @param[in] crc  QIMU_WIRE_CRC_INIT to start, or the return value of a previous call to continue
 * @param[in] data bytes
 * @param[in] len  number of bytes
 * @return the running CRC; xor with QIMU_WIRE_CRC_XOROUT to finish
 */
uint32_t qimu_wire_crc32c_update(uint32_t crc, const uint8_t *data, size_t len);

/**
 * @brief Encode one frame: header, body, CRC, COBS, delimiter. Stateless.
 * @param[in]  header   version, type, seq and timestamp written as given
 * @param[in]  body     body bytes (may be NULL when body_len is 0)
 * @param[in]  body_len at most QIMU_WIRE_MAX_BODY
 * @param[out] out      frame bytes, ending with the delimiter
 * @param[in]  out_size capacity of out; QIMU_WIRE_FRAME_SIZE(body_len) is always enough
 * @return bytes written, or 0 when body_len is too long or out too small (out then undefined)
 */
size_t qimu_wire_encode_frame(const qimu_wire_header *header, const uint8_t *body, size_t body_len,
                              uint8_t *out, size_t out_size);

/** @brief Start a sender: the first frame gets seq 0. */
void qimu_wire_encoder_init(qimu_wire_encoder *enc);

/**
 * @brief Encode a frame with the sender's next sequence number (which then advances).
 * @return bytes written, or 0 (and seq unchanged) when the body is too long or out too small
 */
size_t qimu_wire_encode(qimu_wire_encoder *enc, uint8_t type, uint32_t timestamp_us,
                        const uint8_t *body, size_t body_len, uint8_t *out, size_t out_size);

/**
 * @brief Pack an orientation body (QIMU_WIRE_ORIENTATION_BODY_SIZE bytes).
 * The pack/unpack pairs below are each other's inverse; floats travel as IEEE-754 binary32 bits.
 */
void qimu_wire_pack_orientation(const qimu_wire_orientation *m,
                                uint8_t body[QIMU_WIRE_ORIENTATION_BODY_SIZE]);
/** @brief Pack a raw sample body (QIMU_WIRE_RAW_BODY_SIZE bytes). */
void qimu_wire_pack_raw(const qimu_wire_raw *m, uint8_t body[QIMU_WIRE_RAW_BODY_SIZE]);
/** @brief Pack a status body (QIMU_WIRE_STATUS_BODY_SIZE bytes). */
void qimu_wire_pack_status(const qimu_wire_status *m, uint8_t body[QIMU_WIRE_STATUS_BODY_SIZE]);
/** @brief Pack a device info body (QIMU_WIRE_DEVICE_INFO_BODY_SIZE bytes). */
void qimu_wire_pack_device_info(const qimu_wire_device_info *m,
                                uint8_t body[QIMU_WIRE_DEVICE_INFO_BODY_SIZE]);

/** @brief Pack a filter internals body (QIMU_WIRE_INTERNALS_BODY_SIZE bytes). */
void qimu_wire_pack_internals(const qimu_wire_internals *m,
                              uint8_t body[QIMU_WIRE_INTERNALS_BODY_SIZE]);

/** @brief Encode an orientation frame (QIMU_WIRE_ORIENTATION_FRAME_SIZE bytes). */
size_t qimu_wire_encode_orientation(qimu_wire_encoder *enc, uint32_t timestamp_us,
                                    const qimu_wire_orientation *m, uint8_t *out, size_t out_size);
/** @brief Encode a raw sample frame (QIMU_WIRE_RAW_FRAME_SIZE bytes). */
size_t qimu_wire_encode_raw(qimu_wire_encoder *enc, uint32_t timestamp_us, const qimu_wire_raw *m,
                            uint8_t *out, size_t out_size);
/** @brief Encode a status frame (QIMU_WIRE_STATUS_FRAME_SIZE bytes). */
size_t qimu_wire_encode_status(qimu_wire_encoder *enc, uint32_t timestamp_us,
                               const qimu_wire_status *m, uint8_t *out, size_t out_size);
/** @brief Encode a device info frame (QIMU_WIRE_DEVICE_INFO_FRAME_SIZE bytes). */
size_t qimu_wire_encode_device_info(qimu_wire_encoder *enc, uint32_t timestamp_us,
                                    const qimu_wire_device_info *m, uint8_t *out, size_t out_size);

/** @brief Encode a filter internals frame (QIMU_WIRE_INTERNALS_FRAME_SIZE bytes). */
size_t qimu_wire_encode_internals(qimu_wire_encoder *enc, uint32_t timestamp_us,
                                  const qimu_wire_internals *m, uint8_t *out, size_t out_size);

/**
 * @brief Secondary line mode: one orientation as a text line for serial plotters.
 *
 * Writes "w:0.707107 x:0.000000 y:0.000000 z:0.707107 flags:3\r\n": each component rounded to
 * six decimals (half away from zero), flags in decimal. No sequence number and no check: this
 * mode is for eyes and plotters, the binary frames are for recording.
 * @return characters written (no terminating NUL is written), or 0 when out is too small
 *         (QIMU_WIRE_LINE_MAX is always enough)
 */
size_t qimu_wire_line_orientation(const qimu_wire_orientation *m, char *out, size_t out_size);
#define QIMU_WIRE_LINE_MAX 64u

/* --- Decoding --------------------------------------------------------------------------- */

/** What the decoder has counted since init. All counters wrap. */
typedef struct {
    uint32_t frames;         /**< frames accepted (CRC good, version known) */
    uint32_t crc_errors;     /**< frames whose CRC did not match */
    uint32_t framing_errors; /**< byte runs that are not valid COBS (truncated, dropped bytes) */
    uint32_t oversize;       /**< byte runs longer than QIMU_WIRE_MAX_FRAME */
    uint32_t too_short;      /**< valid COBS shorter than header + CRC */
    uint32_t bad_version;    /**< CRC good but version not QIMU_WIRE_VERSION: skipped */
    uint32_t unknown_type;   /**< accepted frames of a type this library does not know */
    uint32_t malformed;      /**< known type with a body shorter than its version-1 size */
    uint32_t lost;           /**< frames missing according to the sequence numbers */
} qimu_wire_counters;

/** A decoded frame. body points into the decoder and is valid until the next push. */
typedef struct {
    qimu_wire_header header;
    const uint8_t *body;
    size_t body_len;
} qimu_wire_frame;

/** Receiver state: one partial frame and the counters. Members are private but counters. */
typedef struct {
    uint8_t buf[QIMU_WIRE_MAX_PAYLOAD]; /* decoded bytes of the frame being received */
    size_t len;                         /* decoded bytes in buf */
    size_t raw_len;                     /* wire bytes since the last delimiter */
    uint8_t block_left;                 /* data bytes left in the current COBS block */
    uint8_t block_code;                 /* code byte of the current block (0: none yet) */
    uint8_t have_seq;                   /* a frame has been accepted: next_seq is valid */
    uint16_t next_seq;                  /* seq expected next */
    qimu_wire_counters counters;
} qimu_wire_decoder;

/** @brief Start (or restart) a receiver: no partial frame, counters zero, no sequence yet. */
void qimu_wire_decoder_init(qimu_wire_decoder *dec);

/**
 * @brief Feed one received byte.
 * @param[in,out] dec   receiver
 * @param[in]     byte  next byte from the wire
 * @param[out]    frame filled when the return value is 1
 * @return 1 when this byte completed a good frame (of any type, known or not), else 0.
 *         Errors never stop the decoder: they are counted and it resynchronizes at the next
 *         delimiter, so at most the frame that contained the damage is lost.
 */
int qimu_wire_decoder_push(qimu_wire_decoder *dec, uint8_t byte, qimu_wire_frame *frame);

/**
 * @brief Parse a frame's body. Each returns 1 on success, 0 when the frame is of another type
 *        or its body is shorter than the version-1 size (bytes beyond it are ignored).
 */
int qimu_wire_parse_orientation(const qimu_wire_frame *frame, qimu_wire_orientation *m);
/** @brief Parse a raw sample frame; 1 on success. */
int qimu_wire_parse_raw(const qimu_wire_frame *frame, qimu_wire_raw *m);
/** @brief Parse a status frame; 1 on success. */
int qimu_wire_parse_status(const qimu_wire_frame *frame, qimu_wire_status *m);
/** @brief Parse a device info frame; 1 on success. */
int qimu_wire_parse_device_info(const qimu_wire_frame *frame, qimu_wire_device_info *m);
/** @brief Parse a filter internals frame; 1 on success. */
int qimu_wire_parse_internals(const qimu_wire_frame *frame, qimu_wire_internals *m);

#ifdef __cplusplus
}
#endif

#endif /* QIMU_WIRE_H */
