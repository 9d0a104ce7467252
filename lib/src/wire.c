/* SPDX-License-Identifier: MIT */
#include "qimu/wire.h"

#include <string.h>

/* CRC-32C, reflected (Castagnoli polynomial QIMU_WIRE_CRC_POLY_REFLECTED; Ross Williams, "A
 * painless guide to CRC error detection algorithms", 1993, section 10, the table-driven
 * reflected algorithm). crc_step8() shifts the eight low bits of the register out: with the
 * next byte (or the low byte of a little-endian word) xored in first, that is one byte of the
 * message. Two tables, chosen at compile time, both const (in flash on a microcontroller):
 *   default                      256 entries (1024 bytes), one lookup per byte;
 *   QIMU_WIRE_CRC_NIBBLE_TABLE   16 entries (64 bytes), two lookups per byte (AVR's default).
 * Entry i is the CRC register after shifting the byte (or nibble) i through the polynomial. */
#if defined(QIMU_WIRE_CRC_NIBBLE_TABLE) || defined(__AVR__)
/* (AVR keeps const data in its 2-16 KB of RAM unless placed with PROGMEM, which is not C: the
 * nibble table is the default there.) */
static const uint32_t crc32c_nibble[16] = {
    0x00000000u, 0x105EC76Fu, 0x20BD8EDEu, 0x30E349B1u, 0x417B1DBCu, 0x5125DAD3u,
    0x61C69362u, 0x7198540Du, 0x82F63B78u, 0x92A8FC17u, 0xA24BB5A6u, 0xB21572C9u,
    0xC38D26C4u, 0xD3D3E1ABu, 0xE330A81Au, 0xF36E6F75u,
};

static uint32_t crc_step8(uint32_t crc)
{
    crc = (crc >> 4) ^ crc32c_nibble[crc & 0x0Fu];
    return (crc >> 4) ^ crc32c_nibble[crc & 0x0Fu];
}
#else
static const uint32_t crc32c_byte[256] = {
    0x00000000u, 0xF26B8303u, 0xE13B70F7u, 0x1350F3F4u, 0xC79A971Fu, 0x35F1141Cu, 0x26A1E7E8u,
    0xD4CA64EBu, 0x8AD958CFu, 0x78B2DBCCu, 0x6BE22838u, 0x9989AB3Bu, 0x4D43CFD0u, 0xBF284CD3u,
    0xAC78BF27u, 0x5E133C24u, 0x105EC76Fu, 0xE235446Cu, 0xF165B798u, 0x030E349Bu, 0xD7C45070u,
    0x25AFD373u, 0x36FF2087u, 0xC494A384u, 0x9A879FA0u, 0x68EC1CA3u, 0x7BBCEF57u, 0x89D76C54u,
    0x5D1D08BFu, 0xAF768BBCu, 0xBC267848u, 0x4E4DFB4Bu, 0x20BD8EDEu, 0xD2D60DDDu, 0xC186FE29u,
    0x33ED7D2Au, 0xE72719C1u, 0x154C9AC2u, 0x061C6936u, 0xF477EA35u, 0xAA64D611u, 0x580F5512u,
    0x4B5FA6E6u, 0xB93425E5u, 0x6DFE410Eu, 0x9F95C20Du, 0x8CC531F9u, 0x7EAEB2FAu, 0x30E349B1u,
    0xC288CAB2u, 0xD1D83946u, 0x23B3BA45u, 0xF779DEAEu, 0x05125DADu, 0x1642AE59u, 0xE4292D5Au,
    0xBA3A117Eu, 0x4851927Du, 0x5B016189u, 0xA96AE28Au, 0x7DA08661u, 0x8FCB0562u, 0x9C9BF696u,
    0x6EF07595u, 0x417B1DBCu, 0xB3109EBFu, 0xA0406D4Bu, 0x522BEE48u, 0x86E18AA3u, 0x748A09A0u,
    0x67DAFA54u, 0x95B17957u, 0xCBA24573u, 0x39C9C670u, 0x2A993584u, 0xD8F2B687u, 0x0C38D26Cu,
    0xFE53516Fu, 0xED03A29Bu, 0x1F682198u, 0x5125DAD3u, 0xA34E59D0u, 0xB01EAA24u, 0x42752927u,
    0x96BF4DCCu, 0x64D4CECFu, 0x77843D3Bu, 0x85EFBE38u, 0xDBFC821Cu, 0x2997011Fu, 0x3AC7F2EBu,
    0xC8AC71E8u, 0x1C661503u, 0xEE0D9600u, 0xFD5D65F4u, 0x0F36E6F7u, 0x61C69362u, 0x93AD1061u,
    0x80FDE395u, 0x72966096u, 0xA65C047Du, 0x5437877Eu, 0x4767748Au, 0xB50CF789u, 0xEB1FCBADu,
    0x197448AEu, 0x0A24BB5Au, 0xF84F3859u, 0x2C855CB2u, 0xDEEEDFB1u, 0xCDBE2C45u, 0x3FD5AF46u,
    0x7198540Du, 0x83F3D70Eu, 0x90A324FAu, 0x62C8A7F9u, 0xB602C312u, 0x44694011u, 0x5739B3E5u,
    0xA55230E6u, 0xFB410CC2u, 0x092A8FC1u, 0x1A7A7C35u, 0xE811FF36u, 0x3CDB9BDDu, 0xCEB018DEu,
    0xDDE0EB2Au, 0x2F8B6829u, 0x82F63B78u, 0x709DB87Bu, 0x63CD4B8Fu, 0x91A6C88Cu, 0x456CAC67u,
    0xB7072F64u, 0xA457DC90u, 0x563C5F93u, 0x082F63B7u, 0xFA44E0B4u, 0xE9141340u, 0x1B7F9043u,
    0xCFB5F4A8u, 0x3DDE77ABu, 0x2E8E845Fu, 0xDCE5075Cu, 0x92A8FC17u, 0x60C37F14u, 0x73938CE0u,
    0x81F80FE3u, 0x55326B08u, 0xA759E80Bu, 0xB4091BFFu, 0x466298FCu, 0x1871A4D8u, 0xEA1A27DBu,
    0xF94AD42Fu, 0x0B21572Cu, 0xDFEB33C7u, 0x2D80B0C4u, 0x3ED04330u, 0xCCBBC033u, 0xA24BB5A6u,
    0x502036A5u, 0x4370C551u, 0xB11B4652u, 0x65D122B9u, 0x97BAA1BAu, 0x84EA524Eu, 0x7681D14Du,
    0x2892ED69u, 0xDAF96E6Au, 0xC9A99D9Eu, 0x3BC21E9Du, 0xEF087A76u, 0x1D63F975u, 0x0E330A81u,
    0xFC588982u, 0xB21572C9u, 0x407EF1CAu, 0x532E023Eu, 0xA145813Du, 0x758FE5D6u, 0x87E466D5u,
    0x94B49521u, 0x66DF1622u, 0x38CC2A06u, 0xCAA7A905u, 0xD9F75AF1u, 0x2B9CD9F2u, 0xFF56BD19u,
    0x0D3D3E1Au, 0x1E6DCDEEu, 0xEC064EEDu, 0xC38D26C4u, 0x31E6A5C7u, 0x22B65633u, 0xD0DDD530u,
    0x0417B1DBu, 0xF67C32D8u, 0xE52CC12Cu, 0x1747422Fu, 0x49547E0Bu, 0xBB3FFD08u, 0xA86F0EFCu,
    0x5A048DFFu, 0x8ECEE914u, 0x7CA56A17u, 0x6FF599E3u, 0x9D9E1AE0u, 0xD3D3E1ABu, 0x21B862A8u,
    0x32E8915Cu, 0xC083125Fu, 0x144976B4u, 0xE622F5B7u, 0xF5720643u, 0x07198540u, 0x590AB964u,
    0xAB613A67u, 0xB831C993u, 0x4A5A4A90u, 0x9E902E7Bu, 0x6CFBAD78u, 0x7FAB5E8Cu, 0x8DC0DD8Fu,
    0xE330A81Au, 0x115B2B19u, 0x020BD8EDu, 0xF0605BEEu, 0x24AA3F05u, 0xD6C1BC06u, 0xC5914FF2u,
    0x37FACCF1u, 0x69E9F0D5u, 0x9B8273D6u, 0x88D28022u, 0x7AB90321u, 0xAE7367CAu, 0x5C18E4C9u,
    0x4F48173Du, 0xBD23943Eu, 0xF36E6F75u, 0x0105EC76u, 0x12551F82u, 0xE03E9C81u, 0x34F4F86Au,
    0xC69F7B69u, 0xD5CF889Du, 0x27A40B9Eu, 0x79B737BAu, 0x8BDCB4B9u, 0x988C474Du, 0x6AE7C44Eu,
    0xBE2DA0A5u, 0x4C4623A6u, 0x5F16D052u, 0xAD7D5351u,
};

#if defined(__ARM_ARCH_6M__)
/* ARMv6-M loads have no scaled register offset: the byte offset of the entry, (crc & 0xFF) * 4,
 * is two shifts, where the index form costs a mask constant, a copy and a shift. */
static uint32_t crc_step8(uint32_t crc)
{
    const unsigned char *table = (const unsigned char *)crc32c_byte;
    uint32_t entry;
    memcpy(&entry, table + ((crc << 24) >> 22), sizeof entry);
    return (crc >> 8) ^ entry;
}
#else
static uint32_t crc_step8(uint32_t crc)
{
    return (crc >> 8) ^ crc32c_byte[(uint8_t)crc];
}
#endif
#endif

uint32_t qimu_wire_crc32c_update(uint32_t crc, const uint8_t *data, size_t len)
{
    size_t i;
    for (i = 0; i < len; i++) {
        crc = crc_step8(crc ^ data[i]);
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

static uint32_t f32_bits(float v)
{
    uint32_t bits;
    memcpy(&bits, &v, sizeof bits);
    return bits;
}

static void put_f32(uint8_t *p, float v)
{
    put_u32(p, f32_bits(v));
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

/* One pass from fields to frame bytes: every payload byte is produced once, fed to the CRC
 * and COBS-stuffed into the output as it is produced (no payload buffer, no second pass).
 *
 * COBS (Cheshire and Baker, "Consistent Overhead Byte Stuffing", IEEE/ACM Trans. Networking
 * 7(2), 1999, section 3): every run of non-zero bytes is preceded by a code byte of run length
 * + 1, which also stands for the zero that followed the run. So the frame is out[0] followed by
 * the payload, each zero byte of the payload (and out[0]) replaced by the distance to the next
 * zero (or to the end of the payload). Payload bytes are written one position behind their
 * index as they come; `code` is the position of the last zero so far (out[0] at first), and a
 * zero or the end of the payload writes the distance there. A payload is at most
 * QIMU_WIRE_MAX_PAYLOAD = 254 bytes, so every distance fits a code (at most 0xFF) and a run
 * never needs the split that COBS makes after 254 non-zero bytes.
 *
 * Words are the little-endian byte order of the wire (four consecutive payload bytes as one
 * uint32_t, the first byte in the low bits). Whether a word holds a zero byte at all is
 * Mycroft's test (Anderson, "Bit Twiddling Hacks", "Determine if a word has a zero byte"):
 * (v - 0x01010101) & ~v & 0x80808080 is non-zero exactly when some byte of v is zero; only then
 * are its bytes looked at one by one. */
#if defined(__GNUC__)
#define SINK_INLINE __attribute__((always_inline)) inline
#else
#define SINK_INLINE inline
#endif

typedef struct {
    uint8_t *code; /* the position of the last zero so far */
    uint8_t *o;    /* the next output byte */
    uint32_t crc;  /* CRC register over the payload so far */
} frame_sink;

static uint32_t has_zero_byte(uint32_t v)
{
    return (v - 0x01010101u) & ~v & 0x80808080u;
}

/* The byte just written at p: a zero closes the run at code; the new last zero. */
static SINK_INLINE uint8_t *close_run(uint8_t *code, uint8_t *p, uint32_t byte)
{
    if ((byte & 0xFFu) == 0u) {
        *code = (uint8_t)(p - code);
        return p;
    }
    return code;
}

static SINK_INLINE void cobs_u8(frame_sink *s, uint32_t byte)
{
    uint8_t *p = s->o++;
    *p = (uint8_t)byte;
    s->code = close_run(s->code, p, byte);
}

static SINK_INLINE void cobs_u16(frame_sink *s, uint32_t v)
{
    uint8_t *p = s->o;
    put_u16(p, (uint16_t)v);
    s->o = p + 2;
    if (has_zero_byte(v | 0xFFFF0000u) != 0u) {
        s->code = close_run(close_run(s->code, p, v), p + 1, v >> 8);
    }
}

static SINK_INLINE void cobs_u32(frame_sink *s, uint32_t v)
{
    uint8_t *p = s->o;
    put_u32(p, v);
    s->o = p + 4;
    if (has_zero_byte(v) != 0u) {
        uint8_t *code = close_run(close_run(s->code, p, v), p + 1, v >> 8);
        s->code = close_run(close_run(code, p + 2, v >> 16), p + 3, v >> 24);
    }
}

/* Four payload bytes: v's bytes, low first. */
static SINK_INLINE void sink_u32(frame_sink *s, uint32_t v)
{
    s->crc = crc_step8(crc_step8(crc_step8(crc_step8(s->crc ^ v))));
    cobs_u32(s, v);
}

static SINK_INLINE void sink_u8(frame_sink *s, uint32_t byte)
{
    s->crc = crc_step8(s->crc ^ (byte & 0xFFu));
    cobs_u8(s, byte);
}

/* Two payload bytes: v's low half, low byte first. */
static SINK_INLINE void sink_u16(frame_sink *s, uint32_t v)
{
    s->crc = crc_step8(crc_step8(s->crc ^ (v & 0xFFFFu)));
    cobs_u16(s, v);
}

/* The two halves (low half first) of four payload bytes. */
static SINK_INLINE uint32_t halves(uint32_t lo, uint32_t hi)
{
    return (lo & 0xFFFFu) | (hi << 16);
}

/* Open the run and write the header (version, type, seq, timestamp_us). */
static SINK_INLINE void sink_begin(frame_sink *s, uint8_t *out, const qimu_wire_header *h)
{
    s->code = out;
    s->o = out + 1;
    s->crc = QIMU_WIRE_CRC_INIT;
    sink_u32(s, halves((uint32_t)h->version | ((uint32_t)h->type << 8), h->seq));
    sink_u32(s, h->timestamp_us);
}

/* The CRC (not part of what it covers), the last run's code, the delimiter; bytes written. */
static SINK_INLINE size_t sink_end(frame_sink *s, const uint8_t *out)
{
    cobs_u32(s, s->crc ^ QIMU_WIRE_CRC_XOROUT);
    *s->code = (uint8_t)(s->o - s->code); /* the end of the payload closes the last run */
    *s->o++ = QIMU_WIRE_DELIMITER;
    return (size_t)(s->o - out);
}

size_t qimu_wire_encode_frame(const qimu_wire_header *header, const uint8_t *body, size_t body_len,
                              uint8_t *out, size_t out_size)
{
    frame_sink s;
    size_t i = 0;
    if (body_len > QIMU_WIRE_MAX_BODY || out_size < QIMU_WIRE_FRAME_SIZE(body_len)) {
        return 0;
    }
    sink_begin(&s, out, header);
    for (; i + 4u <= body_len; i += 4u) {
        sink_u32(&s, get_u32(&body[i]));
    }
    for (; i < body_len; i++) {
        sink_u8(&s, body[i]);
    }
    return sink_end(&s, out);
}

void qimu_wire_encoder_init(qimu_wire_encoder *enc)
{
    enc->seq = 0;
}

/* The sender's next header; NULL when out cannot hold a frame of body_len bytes. */
static const qimu_wire_header *next_header(qimu_wire_encoder *enc, qimu_wire_header *h,
                                           uint8_t type, uint32_t timestamp_us, size_t body_len,
                                           size_t out_size)
{
    if (out_size < QIMU_WIRE_FRAME_SIZE(body_len)) {
        return NULL;
    }
    h->version = (uint8_t)QIMU_WIRE_VERSION;
    h->type = type;
    h->seq = enc->seq;
    h->timestamp_us = timestamp_us;
    enc->seq = (uint16_t)(enc->seq + 1u);
    return h;
}

size_t qimu_wire_encode(qimu_wire_encoder *enc, uint8_t type, uint32_t timestamp_us,
                        const uint8_t *body, size_t body_len, uint8_t *out, size_t out_size)
{
    qimu_wire_header h;
    if (body_len > QIMU_WIRE_MAX_BODY ||
        next_header(enc, &h, type, timestamp_us, body_len, out_size) == NULL) {
        return 0;
    }
    return qimu_wire_encode_frame(&h, body, body_len, out, out_size);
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

/* The two per-sample frames are encoded from their fields directly (the bytes of
 * qimu_wire_pack_orientation / qimu_wire_pack_raw, in the same order), the others through their
 * packed bodies. */
size_t qimu_wire_encode_orientation(qimu_wire_encoder *enc, uint32_t timestamp_us,
                                    const qimu_wire_orientation *m, uint8_t *out, size_t out_size)
{
    qimu_wire_header h;
    frame_sink s;
    if (next_header(enc, &h, (uint8_t)QIMU_WIRE_TYPE_ORIENTATION, timestamp_us,
                    QIMU_WIRE_ORIENTATION_BODY_SIZE, out_size) == NULL) {
        return 0;
    }
    sink_begin(&s, out, &h);
    sink_u32(&s, (uint32_t)m->q.w);
    sink_u32(&s, (uint32_t)m->q.x);
    sink_u32(&s, (uint32_t)m->q.y);
    sink_u32(&s, (uint32_t)m->q.z);
    sink_u16(&s, m->flags);
    return sink_end(&s, out);
}

size_t qimu_wire_encode_raw(qimu_wire_encoder *enc, uint32_t timestamp_us, const qimu_wire_raw *m,
                            uint8_t *out, size_t out_size)
{
    qimu_wire_header h;
    frame_sink s;
    uint32_t gyro_scale = f32_bits(m->gyro_scale_rad_s);
    uint32_t accel_scale = f32_bits(m->accel_scale_m_s2);
    uint32_t mag_scale = f32_bits(m->mag_scale_ut);
    if (next_header(enc, &h, (uint8_t)QIMU_WIRE_TYPE_RAW, timestamp_us, QIMU_WIRE_RAW_BODY_SIZE,
                    out_size) == NULL) {
        return 0;
    }
    sink_begin(&s, out, &h);
    sink_u32(&s, halves((uint16_t)m->gyro[0], (uint16_t)m->gyro[1]));
    sink_u32(&s, halves((uint16_t)m->gyro[2], (uint16_t)m->accel[0]));
    sink_u32(&s, halves((uint16_t)m->accel[1], (uint16_t)m->accel[2]));
    sink_u32(&s, halves((uint16_t)m->mag[0], (uint16_t)m->mag[1]));
    sink_u32(&s, halves((uint16_t)m->mag[2], gyro_scale));
    sink_u32(&s, halves(gyro_scale >> 16, accel_scale));
    sink_u32(&s, halves(accel_scale >> 16, mag_scale));
    sink_u32(&s, halves(mag_scale >> 16, m->flags));
    return sink_end(&s, out);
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
