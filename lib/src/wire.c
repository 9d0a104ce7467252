/* SPDX-License-Identifier: MIT */
#include "qimu/wire.h"

#include <string.h>

/* CRC-32C, reflected, four bits at a time: a 64-byte table is the compromise between the
 * 1 KiB byte table and the bitwise loop on a Cortex-M0+ (two lookups per byte). The entries are
 * crc(i) for the nibble i with polynomial QIMU_WIRE_CRC_POLY_REFLECTED (Castagnoli, Koopman,
 * Ross Williams' "A painless guide to CRC error detection algorithms", table-driven method). */
static const uint32_t crc32c_nibble[16] = {
    0x00000000u, 0x105EC76Fu, 0x20BD8EDEu, 0x30E349B1u, 0x417B1DBCu, 0x5125DAD3u,
    0x61C69362u, 0x7198540Du, 0x82F63B78u, 0x92A8FC17u, 0xA24BB5A6u, 0xB21572C9u,
    0xC38D26C4u, 0xD3D3E1ABu, 0xE330A81Au, 0xF36E6F75u,
};

uint32_t qimu_wire_crc32c_update(uint32_t crc, const uint8_t *data, size_t len)
{
    size_t i;
    for (i = 0; i < len; i++) {
        crc ^= data[i];
        crc = (crc >> 4) ^ crc32c_nibble[crc & 0x0Fu];
        crc = (crc >> 4) ^ crc32c_nibble[crc & 0x0Fu];
    }
    return crc;
}

static uint32_t crc32c(const uint8_t *data, size_t len)
{
    return qimu_wire_crc32c_update(QIMU_WIRE_CRC_INIT, data, len) ^ QIMU_WIRE_CRC_XOROUT;
}

/* Little-endian field access, byte by byte: no alignment or host byte order assumed. */
static void put_u16(uint8_t *p, uint16_t v)
{
    p[0] = (uint8_t)(v & 0xFFu);
    p[1] = (uint8_t)(v >> 8);
}

static void put_u32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)(v & 0xFFu);
    p[1] = (uint8_t)((v >> 8) & 0xFFu);
    p[2] = (uint8_t)((v >> 16) & 0xFFu);
    p[3] = (uint8_t)(v >> 24);
}

static void put_i16(uint8_t *p, int16_t v)
{
    put_u16(p, (uint16_t)v);
}

static void put_i32(uint8_t *p, int32_t v)
{
    put_u32(p, (uint32_t)v);
}

static void put_f32(uint8_t *p, float v)
{
    uint32_t bits;
    memcpy(&bits, &v, sizeof bits);
    put_u32(p, bits);
}

static uint16_t get_u16(const uint8_t *p)
{
    return (uint16_t)((uint16_t)p[0] | (uint16_t)((uint16_t)p[1] << 8));
}

static uint32_t get_u32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

/* Two's complement reinterpretation without implementation-defined conversions. */
static int16_t get_i16(const uint8_t *p)
{
    uint16_t u = get_u16(p);
    return u < 0x8000u ? (int16_t)u : (int16_t)(-(int16_t)(0xFFFFu - u) - 1);
}

static int32_t get_i32(const uint8_t *p)
{
    uint32_t u = get_u32(p);
    return u < 0x80000000u ? (int32_t)u : (int32_t)(-(int32_t)(0xFFFFFFFFu - u) - 1);
}

static float get_f32(const uint8_t *p)
{
    uint32_t bits = get_u32(p);
    float v;
    memcpy(&v, &bits, sizeof v);
    return v;
}

/* --- Encoding --------------------------------------------------------------------------- */

/* COBS (Cheshire and Baker, "Consistent Overhead Byte Stuffing", IEEE/ACM Trans. Networking
 * 7(2), 1999, section 3): every run of up to 254 non-zero bytes is preceded by a code byte of
 * run length + 1; a code below 0xFF also stands for the zero that followed the run. Since a
 * payload is at most 254 bytes there is exactly one code byte per zero plus one. */
static size_t cobs_encode(const uint8_t *in, size_t len, uint8_t *out)
{
    size_t code_at = 0;
    size_t o = 1;
    uint8_t code = 1;
    size_t i;
    for (i = 0; i < len; i++) {
        if (in[i] == 0u) {
            out[code_at] = code;
            code_at = o++;
            code = 1;
        } else {
            out[o++] = in[i];
            code++;
            if (code == 0xFFu && i + 1u < len) {
                out[code_at] = code;
                code_at = o++;
                code = 1;
            }
        }
    }
    out[code_at] = code;
    return o;
}

size_t qimu_wire_encode_frame(const qimu_wire_header *header, const uint8_t *body, size_t body_len,
                              uint8_t *out, size_t out_size)
{
    uint8_t payload[QIMU_WIRE_MAX_PAYLOAD];
    size_t n = QIMU_WIRE_HEADER_SIZE + body_len + QIMU_WIRE_CRC_SIZE;
    size_t written;
    if (body_len > QIMU_WIRE_MAX_BODY || out_size < n + 2u) {
        return 0;
    }
    payload[0] = header->version;
    payload[1] = header->type;
    put_u16(&payload[2], header->seq);
    put_u32(&payload[4], header->timestamp_us);
    if (body_len > 0u) {
        memcpy(&payload[QIMU_WIRE_HEADER_SIZE], body, body_len);
    }
    put_u32(&payload[n - QIMU_WIRE_CRC_SIZE], crc32c(payload, n - QIMU_WIRE_CRC_SIZE));
    written = cobs_encode(payload, n, out);
    out[written++] = QIMU_WIRE_DELIMITER;
    return written;
}

void qimu_wire_encoder_init(qimu_wire_encoder *enc)
{
    enc->seq = 0;
}

size_t qimu_wire_encode(qimu_wire_encoder *enc, uint8_t type, uint32_t timestamp_us,
                        const uint8_t *body, size_t body_len, uint8_t *out, size_t out_size)
{
    qimu_wire_header h;
    size_t n;
    h.version = (uint8_t)QIMU_WIRE_VERSION;
    h.type = type;
    h.seq = enc->seq;
    h.timestamp_us = timestamp_us;
    n = qimu_wire_encode_frame(&h, body, body_len, out, out_size);
    if (n > 0u) {
        enc->seq = (uint16_t)(enc->seq + 1u);
    }
    return n;
}

void qimu_wire_pack_orientation(const qimu_wire_orientation *m,
                                uint8_t body[QIMU_WIRE_ORIENTATION_BODY_SIZE])
{
    put_i32(&body[0], m->q.w);
    put_i32(&body[4], m->q.x);
    put_i32(&body[8], m->q.y);
    put_i32(&body[12], m->q.z);
    put_u16(&body[16], m->flags);
}

void qimu_wire_pack_raw(const qimu_wire_raw *m, uint8_t body[QIMU_WIRE_RAW_BODY_SIZE])
{
    size_t i;
    for (i = 0; i < 3u; i++) {
        put_i16(&body[2u * i], m->gyro[i]);
        put_i16(&body[6u + 2u * i], m->accel[i]);
        put_i16(&body[12u + 2u * i], m->mag[i]);
    }
    put_f32(&body[18], m->gyro_scale_rad_s);
    put_f32(&body[22], m->accel_scale_m_s2);
    put_f32(&body[26], m->mag_scale_ut);
    put_u16(&body[30], m->flags);
}

void qimu_wire_pack_status(const qimu_wire_status *m, uint8_t body[QIMU_WIRE_STATUS_BODY_SIZE])
{
    put_u32(&body[0], m->sample_rate_mhz);
    put_i32(&body[4], m->gyro_bias_urad_s[0]);
    put_i32(&body[8], m->gyro_bias_urad_s[1]);
    put_i32(&body[12], m->gyro_bias_urad_s[2]);
    put_u32(&body[16], m->accel_rejected);
    put_u32(&body[20], m->mag_rejected);
    put_u32(&body[24], m->invalid_samples);
    put_u32(&body[28], m->bus_errors);
    put_u32(&body[32], m->dropped_frames);
}

void qimu_wire_pack_device_info(const qimu_wire_device_info *m,
                                uint8_t body[QIMU_WIRE_DEVICE_INFO_BODY_SIZE])
{
    put_u32(&body[0], m->library_version);
    put_u32(&body[4], m->sample_rate_mhz);
    body[8] = m->earth_frame;
    body[9] = m->core;
    body[10] = 0; /* reserved */
    body[11] = 0;
    memcpy(&body[12], m->sensor, QIMU_WIRE_SENSOR_NAME_SIZE);
}

void qimu_wire_pack_internals(const qimu_wire_internals *m,
                              uint8_t body[QIMU_WIRE_INTERNALS_BODY_SIZE])
{
    size_t i;
    put_i16(&body[0], m->tilt_innovation_cdeg);
    put_i16(&body[2], m->heading_innovation_cdeg);
    put_u32(&body[4], m->accel_reject_ms);
    put_u32(&body[8], m->mag_reject_ms);
    put_u32(&body[12], m->rest_ms);
    for (i = 0; i < 3u; i++) {
        put_i32(&body[16u + 4u * i], m->rest_gyro_lp_urad_s[i]);
    }
    put_u32(&body[28], m->tilt_gain_u_per_s);
    put_u32(&body[32], m->heading_gain_u_per_s);
    put_i32(&body[36], m->mag_ref_h_nt);
    put_i32(&body[40], m->mag_ref_z_nt);
    put_u16(&body[44], m->flags);
}

size_t qimu_wire_encode_orientation(qimu_wire_encoder *enc, uint32_t timestamp_us,
                                    const qimu_wire_orientation *m, uint8_t *out, size_t out_size)
{
    uint8_t body[QIMU_WIRE_ORIENTATION_BODY_SIZE];
    qimu_wire_pack_orientation(m, body);
    return qimu_wire_encode(enc, (uint8_t)QIMU_WIRE_TYPE_ORIENTATION, timestamp_us, body,
                            sizeof body, out, out_size);
}

size_t qimu_wire_encode_raw(qimu_wire_encoder *enc, uint32_t timestamp_us, const qimu_wire_raw *m,
                            uint8_t *out, size_t out_size)
{
    uint8_t body[QIMU_WIRE_RAW_BODY_SIZE];
    qimu_wire_pack_raw(m, body);
    return qimu_wire_encode(enc, (uint8_t)QIMU_WIRE_TYPE_RAW, timestamp_us, body, sizeof body, out,
                            out_size);
}

size_t qimu_wire_encode_status(qimu_wire_encoder *enc, uint32_t timestamp_us,
                               const qimu_wire_status *m, uint8_t *out, size_t out_size)
{
    uint8_t body[QIMU_WIRE_STATUS_BODY_SIZE];
    qimu_wire_pack_status(m, body);
    return qimu_wire_encode(enc, (uint8_t)QIMU_WIRE_TYPE_STATUS, timestamp_us, body, sizeof body,
                            out, out_size);
}

size_t qimu_wire_encode_device_info(qimu_wire_encoder *enc, uint32_t timestamp_us,
                                    const qimu_wire_device_info *m, uint8_t *out, size_t out_size)
{
    uint8_t body[QIMU_WIRE_DEVICE_INFO_BODY_SIZE];
    qimu_wire_pack_device_info(m, body);
    return qimu_wire_encode(enc, (uint8_t)QIMU_WIRE_TYPE_DEVICE_INFO, timestamp_us, body,
                            sizeof body, out, out_size);
}

size_t qimu_wire_encode_internals(qimu_wire_encoder *enc, uint32_t timestamp_us,
                                  const qimu_wire_internals *m, uint8_t *out, size_t out_size)
{
    uint8_t body[QIMU_WIRE_INTERNALS_BODY_SIZE];
    qimu_wire_pack_internals(m, body);
    return qimu_wire_encode(enc, (uint8_t)QIMU_WIRE_TYPE_INTERNALS, timestamp_us, body, sizeof body,
                            out, out_size);
}

/* Appends "<label>:<value with six decimals> " for a Q2.30 value. */
static size_t line_q30(char *out, char label, int32_t raw)
{
    /* |raw| <= 2^31, so |raw| * 10^6 < 2^52: exact in 64 bits; + 2^29 rounds half away from 0. */
    uint32_t mag = raw < 0 ? (uint32_t)(-(raw + 1)) + 1u : (uint32_t)raw;
    uint64_t micro = ((uint64_t)mag * 1000000u + ((uint64_t)1 << 29)) >> 30;
    uint32_t whole = (uint32_t)(micro / 1000000u);
    uint32_t frac = (uint32_t)(micro % 1000000u);
    size_t n = 0;
    int d;
    out[n++] = label;
    out[n++] = ':';
    if (raw < 0 && micro != 0u) {
        out[n++] = '-';
    }
    out[n++] = (char)('0' + whole); /* whole <= 2 */
    out[n++] = '.';
    for (d = 5; d >= 0; d--) {
        out[n + (size_t)d] = (char)('0' + frac % 10u);
        frac /= 10u;
    }
    n += 6u;
    out[n++] = ' ';
    return n;
}

size_t qimu_wire_line_orientation(const qimu_wire_orientation *m, char *out, size_t out_size)
{
    char digits[5];
    size_t n = 0;
    size_t nd = 0;
    uint32_t f = m->flags;
    if (out_size < QIMU_WIRE_LINE_MAX) {
        return 0;
    }
    n += line_q30(&out[n], 'w', m->q.w);
    n += line_q30(&out[n], 'x', m->q.x);
    n += line_q30(&out[n], 'y', m->q.y);
    n += line_q30(&out[n], 'z', m->q.z);
    memcpy(&out[n], "flags:", 6);
    n += 6u;
    do {
        digits[nd++] = (char)('0' + f % 10u);
        f /= 10u;
    } while (f > 0u);
    while (nd > 0u) {
        out[n++] = digits[--nd];
    }
    out[n++] = '\r';
    out[n++] = '\n';
    return n;
}

/* --- Decoding --------------------------------------------------------------------------- */

void qimu_wire_decoder_init(qimu_wire_decoder *dec)
{
    memset(dec, 0, sizeof *dec);
}

static void start_frame(qimu_wire_decoder *dec)
{
    dec->len = 0;
    dec->raw_len = 0;
    dec->block_left = 0;
    dec->block_code = 0;
}

static uint16_t known_body_size(uint8_t type)
{
    switch (type) {
    case QIMU_WIRE_TYPE_ORIENTATION:
        return QIMU_WIRE_ORIENTATION_BODY_SIZE;
    case QIMU_WIRE_TYPE_RAW:
        return QIMU_WIRE_RAW_BODY_SIZE;
    case QIMU_WIRE_TYPE_STATUS:
        return QIMU_WIRE_STATUS_BODY_SIZE;
    case QIMU_WIRE_TYPE_DEVICE_INFO:
        return QIMU_WIRE_DEVICE_INFO_BODY_SIZE;
    case QIMU_WIRE_TYPE_INTERNALS:
        return QIMU_WIRE_INTERNALS_BODY_SIZE;
    default:
        return 0;
    }
}

/* A complete, valid COBS run of dec->len decoded bytes has arrived. */
static int end_frame(qimu_wire_decoder *dec, qimu_wire_frame *frame)
{
    qimu_wire_counters *c = &dec->counters;
    size_t n = dec->len;
    size_t body_len;
    uint16_t seq;
    uint16_t known;
    if (n < QIMU_WIRE_HEADER_SIZE + QIMU_WIRE_CRC_SIZE) {
        c->too_short++;
        return 0;
    }
    if (crc32c(dec->buf, n - QIMU_WIRE_CRC_SIZE) != get_u32(&dec->buf[n - QIMU_WIRE_CRC_SIZE])) {
        c->crc_errors++;
        return 0;
    }
    if (dec->buf[0] != QIMU_WIRE_VERSION) {
        /* A later version may lay the header out differently: trust nothing else in it. */
        c->bad_version++;
        return 0;
    }
    seq = get_u16(&dec->buf[2]);
    if (dec->have_seq) {
        c->lost += (uint16_t)(seq - dec->next_seq);
    }
    dec->have_seq = 1;
    dec->next_seq = (uint16_t)(seq + 1u);

    body_len = n - QIMU_WIRE_HEADER_SIZE - QIMU_WIRE_CRC_SIZE;
    known = known_body_size(dec->buf[1]);
    if (known == 0u) {
        c->unknown_type++;
    } else if (body_len < known) {
        c->malformed++;
        return 0;
    }
    c->frames++;
    frame->header.version = dec->buf[0];
    frame->header.type = dec->buf[1];
    frame->header.seq = seq;
    frame->header.timestamp_us = get_u32(&dec->buf[4]);
    frame->body = &dec->buf[QIMU_WIRE_HEADER_SIZE];
    frame->body_len = body_len;
    return 1;
}

int qimu_wire_decoder_push(qimu_wire_decoder *dec, uint8_t byte, qimu_wire_frame *frame)
{
    int got = 0;
    if (byte == QIMU_WIRE_DELIMITER) {
        if (dec->raw_len > QIMU_WIRE_MAX_FRAME - 1u) {
            /* already counted as oversize when it grew past the limit */
        } else if (dec->raw_len == 0u) {
            /* back-to-back delimiters: an idle line or a sender flushing, not an error */
        } else if (dec->block_left != 0u) {
            dec->counters.framing_errors++;
        } else {
            got = end_frame(dec, frame);
        }
        start_frame(dec);
        return got;
    }
    if (dec->raw_len > QIMU_WIRE_MAX_FRAME - 1u) {
        return 0; /* discarding an oversize run until the next delimiter */
    }
    dec->raw_len++;
    if (dec->raw_len > QIMU_WIRE_MAX_FRAME - 1u) {
        dec->counters.oversize++;
        return 0;
    }
    if (dec->block_left == 0u) {
        /* A code byte. The previous block, unless it was a full 0xFF one, stood for a zero. */
        if (dec->block_code != 0u && dec->block_code != 0xFFu) {
            dec->buf[dec->len++] = 0;
        }
        dec->block_code = byte;
        dec->block_left = (uint8_t)(byte - 1u);
    } else {
        dec->buf[dec->len++] = byte;
        dec->block_left--;
    }
    return 0;
}

static int body_of(const qimu_wire_frame *frame, uint8_t type, size_t size)
{
    return frame->header.type == type && frame->body_len >= size;
}

int qimu_wire_parse_orientation(const qimu_wire_frame *frame, qimu_wire_orientation *m)
{
    const uint8_t *b = frame->body;
    if (!body_of(frame, QIMU_WIRE_TYPE_ORIENTATION, QIMU_WIRE_ORIENTATION_BODY_SIZE)) {
        return 0;
    }
    m->q.w = get_i32(&b[0]);
    m->q.x = get_i32(&b[4]);
    m->q.y = get_i32(&b[8]);
    m->q.z = get_i32(&b[12]);
    m->flags = get_u16(&b[16]);
    return 1;
}

int qimu_wire_parse_raw(const qimu_wire_frame *frame, qimu_wire_raw *m)
{
    const uint8_t *b = frame->body;
    size_t i;
    if (!body_of(frame, QIMU_WIRE_TYPE_RAW, QIMU_WIRE_RAW_BODY_SIZE)) {
        return 0;
    }
    for (i = 0; i < 3u; i++) {
        m->gyro[i] = get_i16(&b[2u * i]);
        m->accel[i] = get_i16(&b[6u + 2u * i]);
        m->mag[i] = get_i16(&b[12u + 2u * i]);
    }
    m->gyro_scale_rad_s = get_f32(&b[18]);
    m->accel_scale_m_s2 = get_f32(&b[22]);
    m->mag_scale_ut = get_f32(&b[26]);
    m->flags = get_u16(&b[30]);
    return 1;
}

int qimu_wire_parse_status(const qimu_wire_frame *frame, qimu_wire_status *m)
{
    const uint8_t *b = frame->body;
    if (!body_of(frame, QIMU_WIRE_TYPE_STATUS, QIMU_WIRE_STATUS_BODY_SIZE)) {
        return 0;
    }
    m->sample_rate_mhz = get_u32(&b[0]);
    m->gyro_bias_urad_s[0] = get_i32(&b[4]);
    m->gyro_bias_urad_s[1] = get_i32(&b[8]);
    m->gyro_bias_urad_s[2] = get_i32(&b[12]);
    m->accel_rejected = get_u32(&b[16]);
    m->mag_rejected = get_u32(&b[20]);
    m->invalid_samples = get_u32(&b[24]);
    m->bus_errors = get_u32(&b[28]);
    m->dropped_frames = get_u32(&b[32]);
    return 1;
}

int qimu_wire_parse_device_info(const qimu_wire_frame *frame, qimu_wire_device_info *m)
{
    const uint8_t *b = frame->body;
    if (!body_of(frame, QIMU_WIRE_TYPE_DEVICE_INFO, QIMU_WIRE_DEVICE_INFO_BODY_SIZE)) {
        return 0;
    }
    m->library_version = get_u32(&b[0]);
    m->sample_rate_mhz = get_u32(&b[4]);
    m->earth_frame = b[8];
    m->core = b[9];
    memcpy(m->sensor, &b[12], QIMU_WIRE_SENSOR_NAME_SIZE);
    return 1;
}

int qimu_wire_parse_internals(const qimu_wire_frame *frame, qimu_wire_internals *m)
{
    const uint8_t *b = frame->body;
    size_t i;
    if (!body_of(frame, QIMU_WIRE_TYPE_INTERNALS, QIMU_WIRE_INTERNALS_BODY_SIZE)) {
        return 0;
    }
    m->tilt_innovation_cdeg = get_i16(&b[0]);
    m->heading_innovation_cdeg = get_i16(&b[2]);
    m->accel_reject_ms = get_u32(&b[4]);
    m->mag_reject_ms = get_u32(&b[8]);
    m->rest_ms = get_u32(&b[12]);
    for (i = 0; i < 3u; i++) {
        m->rest_gyro_lp_urad_s[i] = get_i32(&b[16u + 4u * i]);
    }
    m->tilt_gain_u_per_s = get_u32(&b[28]);
    m->heading_gain_u_per_s = get_u32(&b[32]);
    m->mag_ref_h_nt = get_i32(&b[36]);
    m->mag_ref_z_nt = get_i32(&b[40]);
    m->flags = get_u16(&b[44]);
    return 1;
}
