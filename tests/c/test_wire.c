/* SPDX-License-Identifier: MIT */
#include <criterion/criterion.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "qimu/wire.h"

#define WIRE_VECTORS    "tests/data/wire/vectors.txt"
#define WIRE_MAX_TOKENS 24

/* --- Golden vectors ---------------------------------------------------------------------- */

typedef struct {
    char name[64];
    char kind[16];
    int n;
    char key[WIRE_MAX_TOKENS][32];
    char *val[WIRE_MAX_TOKENS];
    uint8_t frame[2 * QIMU_WIRE_MAX_FRAME];
    size_t frame_len;
} wire_vector;

static char wire_line[8192];

static const char *wire_get(const wire_vector *v, const char *key)
{
    for (int i = 0; i < v->n; i++) {
        if (strcmp(v->key[i], key) == 0) {
            return v->val[i];
        }
    }
    cr_assert_fail("vector %s has no %s", v->name, key);
    return NULL;
}

static long long wire_num(const wire_vector *v, const char *key)
{
    return strtoll(wire_get(v, key), NULL, 0);
}

static void wire_triple(const wire_vector *v, const char *key, long long out[3])
{
    cr_assert_eq(sscanf(wire_get(v, key), "%lld,%lld,%lld", &out[0], &out[1], &out[2]), 3);
}

static size_t wire_hex(const char *hex, uint8_t *out, size_t cap)
{
    size_t n = strlen(hex) / 2;
    cr_assert_leq(n, cap);
    for (size_t i = 0; i < n; i++) {
        unsigned b;
        cr_assert_eq(sscanf(&hex[2 * i], "%2x", &b), 1);
        out[i] = (uint8_t)b;
    }
    return n;
}

static float wire_f32_bits(const wire_vector *v, const char *key)
{
    uint32_t bits = (uint32_t)wire_num(v, key);
    float f;
    memcpy(&f, &bits, sizeof f);
    return f;
}

/* Reads the next vector; 0 at end of file. Values point into wire_line. */
static int wire_next(FILE *f, wire_vector *v)
{
    while (fgets(wire_line, sizeof wire_line, f)) {
        if (wire_line[0] == '#' || wire_line[0] == '\n') {
            continue;
        }
        memset(v, 0, sizeof *v);
        char *save = NULL;
        char *tok = strtok_r(wire_line, " \n", &save);
        snprintf(v->name, sizeof v->name, "%s", tok);
        tok = strtok_r(NULL, " \n", &save);
        snprintf(v->kind, sizeof v->kind, "%s", tok);
        while ((tok = strtok_r(NULL, " \n", &save)) != NULL) {
            char *eq = strchr(tok, '=');
            cr_assert_not_null(eq);
            *eq = '\0';
            cr_assert_lt(v->n, WIRE_MAX_TOKENS);
            snprintf(v->key[v->n], sizeof v->key[v->n], "%s", tok);
            v->val[v->n++] = eq + 1;
        }
        v->frame_len = wire_hex(wire_get(v, "frame"), v->frame, sizeof v->frame);
        return 1;
    }
    return 0;
}

static qimu_wire_header wire_vector_header(const wire_vector *v, uint8_t type)
{
    qimu_wire_header h = {QIMU_WIRE_VERSION, type, (uint16_t)wire_num(v, "seq"),
                          (uint32_t)wire_num(v, "t_us")};
    return h;
}

/* Feeds bytes; returns the number of frames accepted, the last one in *last. */
static int wire_feed(qimu_wire_decoder *dec, const uint8_t *data, size_t n, qimu_wire_frame *last)
{
    int got = 0;
    for (size_t i = 0; i < n; i++) {
        got += qimu_wire_decoder_push(dec, data[i], last);
    }
    return got;
}

static void wire_check_encoded(const wire_vector *v, uint8_t type, const uint8_t *body,
                               size_t body_len)
{
    uint8_t out[QIMU_WIRE_MAX_FRAME];
    qimu_wire_header h = wire_vector_header(v, type);
    size_t n = qimu_wire_encode_frame(&h, body, body_len, out, sizeof out);
    cr_assert_eq(n, v->frame_len, "%s: length %zu, golden %zu", v->name, n, v->frame_len);
    cr_assert_arr_eq(out, v->frame, n, "%s: bytes differ from the golden frame", v->name);
}

static void wire_check_decoded_header(const wire_vector *v, const qimu_wire_frame *fr)
{
    cr_assert_eq(fr->header.version, QIMU_WIRE_VERSION, "%s", v->name);
    cr_assert_eq(fr->header.seq, (uint16_t)wire_num(v, "seq"), "%s", v->name);
    cr_assert_eq(fr->header.timestamp_us, (uint32_t)wire_num(v, "t_us"), "%s", v->name);
}

static void wire_check_orientation(const wire_vector *v, const qimu_wire_frame *fr)
{
    qimu_wire_orientation m = {{(int32_t)wire_num(v, "w"), (int32_t)wire_num(v, "x"),
                                (int32_t)wire_num(v, "y"), (int32_t)wire_num(v, "z")},
                               (uint16_t)wire_num(v, "flags")};
    uint8_t body[QIMU_WIRE_ORIENTATION_BODY_SIZE];
    qimu_wire_orientation got;
    qimu_wire_pack_orientation(&m, body);
    wire_check_encoded(v, QIMU_WIRE_TYPE_ORIENTATION, body, sizeof body);
    cr_assert(qimu_wire_parse_orientation(fr, &got), "%s", v->name);
    cr_assert_eq(memcmp(&got.q, &m.q, sizeof m.q), 0, "%s", v->name);
    cr_assert_eq(got.flags, m.flags, "%s", v->name);
}

static void wire_check_raw(const wire_vector *v, const qimu_wire_frame *fr)
{
    long long g[3], a[3], mg[3];
    qimu_wire_raw m, got;
    uint8_t body[QIMU_WIRE_RAW_BODY_SIZE];
    wire_triple(v, "gyro", g);
    wire_triple(v, "accel", a);
    wire_triple(v, "mag", mg);
    for (int i = 0; i < 3; i++) {
        m.gyro[i] = (int16_t)g[i];
        m.accel[i] = (int16_t)a[i];
        m.mag[i] = (int16_t)mg[i];
    }
    m.gyro_scale_rad_s = wire_f32_bits(v, "gyro_scale_bits");
    m.accel_scale_m_s2 = wire_f32_bits(v, "accel_scale_bits");
    m.mag_scale_ut = wire_f32_bits(v, "mag_scale_bits");
    m.flags = (uint16_t)wire_num(v, "flags");
    qimu_wire_pack_raw(&m, body);
    wire_check_encoded(v, QIMU_WIRE_TYPE_RAW, body, sizeof body);
    cr_assert(qimu_wire_parse_raw(fr, &got));
    cr_assert_arr_eq(got.gyro, m.gyro, sizeof m.gyro);
    cr_assert_arr_eq(got.accel, m.accel, sizeof m.accel);
    cr_assert_arr_eq(got.mag, m.mag, sizeof m.mag);
    cr_assert_eq(memcmp(&got.gyro_scale_rad_s, &m.gyro_scale_rad_s, sizeof(float)), 0);
    cr_assert_eq(memcmp(&got.accel_scale_m_s2, &m.accel_scale_m_s2, sizeof(float)), 0);
    cr_assert_eq(memcmp(&got.mag_scale_ut, &m.mag_scale_ut, sizeof(float)), 0);
    cr_assert_eq(got.flags, m.flags);
}

static void wire_check_status(const wire_vector *v, const qimu_wire_frame *fr)
{
    long long b[3];
    qimu_wire_status m, got;
    uint8_t body[QIMU_WIRE_STATUS_BODY_SIZE];
    wire_triple(v, "bias", b);
    m.sample_rate_mhz = (uint32_t)wire_num(v, "sample_rate_mhz");
    for (int i = 0; i < 3; i++) {
        m.gyro_bias_urad_s[i] = (int32_t)b[i];
    }
    m.accel_rejected = (uint32_t)wire_num(v, "accel_rejected");
    m.mag_rejected = (uint32_t)wire_num(v, "mag_rejected");
    m.invalid_samples = (uint32_t)wire_num(v, "invalid_samples");
    m.bus_errors = (uint32_t)wire_num(v, "bus_errors");
    m.dropped_frames = (uint32_t)wire_num(v, "dropped_frames");
    qimu_wire_pack_status(&m, body);
    wire_check_encoded(v, QIMU_WIRE_TYPE_STATUS, body, sizeof body);
    cr_assert(qimu_wire_parse_status(fr, &got));
    cr_assert_eq(memcmp(&got, &m, sizeof m), 0);
}

static void wire_check_device_info(const wire_vector *v, const qimu_wire_frame *fr)
{
    qimu_wire_device_info m, got;
    uint8_t body[QIMU_WIRE_DEVICE_INFO_BODY_SIZE];
    memset(&m, 0, sizeof m);
    m.library_version = (uint32_t)wire_num(v, "library_version");
    m.sample_rate_mhz = (uint32_t)wire_num(v, "sample_rate_mhz");
    m.earth_frame = (uint8_t)wire_num(v, "earth_frame");
    m.core = (uint8_t)wire_num(v, "core");
    memcpy(m.sensor, wire_get(v, "sensor"), strnlen(wire_get(v, "sensor"), sizeof m.sensor));
    qimu_wire_pack_device_info(&m, body);
    wire_check_encoded(v, QIMU_WIRE_TYPE_DEVICE_INFO, body, sizeof body);
    cr_assert(qimu_wire_parse_device_info(fr, &got));
    cr_assert_eq(got.library_version, m.library_version);
    cr_assert_eq(got.sample_rate_mhz, m.sample_rate_mhz);
    cr_assert_eq(got.earth_frame, m.earth_frame);
    cr_assert_eq(got.core, m.core);
    cr_assert_arr_eq(got.sensor, m.sensor, sizeof m.sensor);
}

static void wire_check_internals(const wire_vector *v, const qimu_wire_frame *fr)
{
    long long lp[3];
    qimu_wire_internals m, got;
    uint8_t body[QIMU_WIRE_INTERNALS_BODY_SIZE];
    memset(&m, 0, sizeof m);
    wire_triple(v, "gyro_lp", lp);
    m.tilt_innovation_cdeg = (int16_t)wire_num(v, "tilt_cdeg");
    m.heading_innovation_cdeg = (int16_t)wire_num(v, "heading_cdeg");
    m.accel_reject_ms = (uint32_t)wire_num(v, "accel_reject_ms");
    m.mag_reject_ms = (uint32_t)wire_num(v, "mag_reject_ms");
    m.rest_ms = (uint32_t)wire_num(v, "rest_ms");
    for (int i = 0; i < 3; i++) {
        m.rest_gyro_lp_urad_s[i] = (int32_t)lp[i];
    }
    m.tilt_gain_u_per_s = (uint32_t)wire_num(v, "tilt_gain");
    m.heading_gain_u_per_s = (uint32_t)wire_num(v, "heading_gain");
    m.mag_ref_h_nt = (int32_t)wire_num(v, "ref_h");
    m.mag_ref_z_nt = (int32_t)wire_num(v, "ref_z");
    m.flags = (uint16_t)wire_num(v, "flags");
    qimu_wire_pack_internals(&m, body);
    wire_check_encoded(v, QIMU_WIRE_TYPE_INTERNALS, body, sizeof body);
    memset(&got, 0xA5, sizeof got);
    cr_assert(qimu_wire_parse_internals(fr, &got), "%s", v->name);
    cr_assert_eq(got.tilt_innovation_cdeg, m.tilt_innovation_cdeg, "%s", v->name);
    cr_assert_eq(got.heading_innovation_cdeg, m.heading_innovation_cdeg, "%s", v->name);
    cr_assert_eq(got.accel_reject_ms, m.accel_reject_ms, "%s", v->name);
    cr_assert_eq(got.mag_reject_ms, m.mag_reject_ms, "%s", v->name);
    cr_assert_eq(got.rest_ms, m.rest_ms, "%s", v->name);
    cr_assert_arr_eq(got.rest_gyro_lp_urad_s, m.rest_gyro_lp_urad_s, sizeof m.rest_gyro_lp_urad_s);
    cr_assert_eq(got.tilt_gain_u_per_s, m.tilt_gain_u_per_s, "%s", v->name);
    cr_assert_eq(got.heading_gain_u_per_s, m.heading_gain_u_per_s, "%s", v->name);
    cr_assert_eq(got.mag_ref_h_nt, m.mag_ref_h_nt, "%s", v->name);
    cr_assert_eq(got.mag_ref_z_nt, m.mag_ref_z_nt, "%s", v->name);
    cr_assert_eq(got.flags, m.flags, "%s", v->name);
    /* a frame of another type is not an internals frame */
    qimu_wire_orientation o;
    cr_assert_not(qimu_wire_parse_orientation(fr, &o));
}

static void wire_check_error(const wire_vector *v)
{
    qimu_wire_decoder dec;
    qimu_wire_frame fr;
    const char *expect = wire_get(v, "expect");
    qimu_wire_decoder_init(&dec);
    cr_assert_eq(wire_feed(&dec, v->frame, v->frame_len, &fr), 0, "%s was accepted", v->name);
    const qimu_wire_counters *c = &dec.counters;
    const struct {
        const char *name;
        uint32_t value;
    } all[] = {{"crc_errors", c->crc_errors},   {"framing_errors", c->framing_errors},
               {"oversize", c->oversize},       {"too_short", c->too_short},
               {"bad_version", c->bad_version}, {"malformed", c->malformed}};
    for (size_t i = 0; i < sizeof all / sizeof all[0]; i++) {
        cr_assert_eq(all[i].value, strcmp(all[i].name, expect) == 0 ? 1u : 0u, "%s: %s = %u",
                     v->name, all[i].name, all[i].value);
    }
    cr_assert_eq(c->frames, 0);
}

Test(wire, golden_vectors_encode_and_decode)
{
    FILE *f = fopen(WIRE_VECTORS, "r");
    cr_assert_not_null(f, "cannot open %s (run from the repository root)", WIRE_VECTORS);
    wire_vector v;
    int count = 0;
    while (wire_next(f, &v)) {
        count++;
        if (strcmp(v.kind, "error") == 0) {
            wire_check_error(&v);
            continue;
        }
        qimu_wire_decoder dec;
        qimu_wire_frame fr;
        qimu_wire_decoder_init(&dec);
        cr_assert_eq(wire_feed(&dec, v.frame, v.frame_len, &fr), 1, "%s not accepted", v.name);
        wire_check_decoded_header(&v, &fr);
        if (strcmp(v.kind, "orientation") == 0) {
            wire_check_orientation(&v, &fr);
        } else if (strcmp(v.kind, "raw") == 0) {
            wire_check_raw(&v, &fr);
        } else if (strcmp(v.kind, "status") == 0) {
            wire_check_status(&v, &fr);
        } else if (strcmp(v.kind, "device_info") == 0) {
            wire_check_device_info(&v, &fr);
        } else if (strcmp(v.kind, "internals") == 0) {
            wire_check_internals(&v, &fr);
        } else {
            cr_assert_str_eq(v.kind, "unknown");
            uint8_t body[QIMU_WIRE_MAX_BODY];
            size_t n = wire_hex(wire_get(&v, "body"), body, sizeof body);
            wire_check_encoded(&v, (uint8_t)wire_num(&v, "type"), body, n);
            cr_assert_eq(fr.header.type, (uint8_t)wire_num(&v, "type"));
            cr_assert_eq(fr.body_len, n);
            cr_assert_arr_eq(fr.body, body, n);
            cr_assert_eq(dec.counters.unknown_type, 1);
            qimu_wire_orientation o;
            cr_assert_not(qimu_wire_parse_orientation(&fr, &o));
        }
    }
    fclose(f);
    cr_assert_geq(count, 17, "only %d vectors read", count);
}

/* --- CRC, encoder, line mode ---------------------------------------------------------------- */

Test(wire, crc32c_check_value)
{
    const uint8_t check[] = "123456789";
    uint32_t crc = qimu_wire_crc32c_update(QIMU_WIRE_CRC_INIT, check, 9) ^ QIMU_WIRE_CRC_XOROUT;
    cr_assert_eq(crc, QIMU_WIRE_CRC_CHECK, "0x%08x", crc);
    /* In pieces gives the same. */
    crc = qimu_wire_crc32c_update(QIMU_WIRE_CRC_INIT, check, 4);
    crc = qimu_wire_crc32c_update(crc, check + 4, 5) ^ QIMU_WIRE_CRC_XOROUT;
    cr_assert_eq(crc, QIMU_WIRE_CRC_CHECK);
}

Test(wire, frame_sizes_match_the_macros)
{
    qimu_wire_encoder enc;
    uint8_t out[QIMU_WIRE_MAX_FRAME];
    qimu_wire_orientation o = {{1 << 30, 0, 0, 0}, 0};
    qimu_wire_raw r;
    qimu_wire_status s;
    qimu_wire_device_info d;
    memset(&r, 0, sizeof r);
    memset(&s, 0, sizeof s);
    memset(&d, 0, sizeof d);
    qimu_wire_encoder_init(&enc);
    cr_assert_eq(qimu_wire_encode_orientation(&enc, 0, &o, out, sizeof out),
                 QIMU_WIRE_ORIENTATION_FRAME_SIZE);
    cr_assert_eq(qimu_wire_encode_raw(&enc, 0, &r, out, sizeof out), QIMU_WIRE_RAW_FRAME_SIZE);
    cr_assert_eq(qimu_wire_encode_status(&enc, 0, &s, out, sizeof out),
                 QIMU_WIRE_STATUS_FRAME_SIZE);
    cr_assert_eq(qimu_wire_encode_device_info(&enc, 0, &d, out, sizeof out),
                 QIMU_WIRE_DEVICE_INFO_FRAME_SIZE);
    qimu_wire_internals in;
    memset(&in, 0, sizeof in);
    cr_assert_eq(qimu_wire_encode_internals(&enc, 0, &in, out, sizeof out),
                 QIMU_WIRE_INTERNALS_FRAME_SIZE);
    cr_assert_eq(QIMU_WIRE_INTERNALS_FRAME_SIZE, 60);
    cr_assert_eq(QIMU_WIRE_ORIENTATION_FRAME_SIZE, 32);
    cr_assert_eq(QIMU_WIRE_MAX_BODY, QIMU_WIRE_MAX_PAYLOAD - QIMU_WIRE_HEADER_SIZE - 4u);
    cr_assert_eq(QIMU_WIRE_FRAME_SIZE(QIMU_WIRE_MAX_BODY), QIMU_WIRE_MAX_FRAME);
}

Test(wire, encoder_numbers_frames_and_wraps)
{
    qimu_wire_encoder enc;
    qimu_wire_decoder dec;
    qimu_wire_frame fr;
    uint8_t out[QIMU_WIRE_MAX_FRAME];
    qimu_wire_orientation o = {{1 << 30, 0, 0, 0}, 0};
    qimu_wire_encoder_init(&enc);
    qimu_wire_decoder_init(&dec);
    for (uint32_t i = 0; i < 70000u; i++) {
        size_t n = qimu_wire_encode_orientation(&enc, i, &o, out, sizeof out);
        cr_assert_eq(wire_feed(&dec, out, n, &fr), 1);
        cr_assert_eq(fr.header.seq, (uint16_t)i);
        cr_assert_eq(fr.header.timestamp_us, i);
    }
    cr_assert_eq(dec.counters.frames, 70000u);
    cr_assert_eq(dec.counters.lost, 0u);
}

Test(wire, encode_refuses_small_buffer_and_long_body)
{
    qimu_wire_encoder enc;
    uint8_t out[QIMU_WIRE_MAX_FRAME + 8];
    uint8_t body[QIMU_WIRE_MAX_BODY + 1];
    qimu_wire_orientation o = {{1 << 30, 0, 0, 0}, 0};
    memset(body, 0x55, sizeof body);
    qimu_wire_encoder_init(&enc);
    cr_assert_eq(
        qimu_wire_encode_orientation(&enc, 0, &o, out, QIMU_WIRE_ORIENTATION_FRAME_SIZE - 1), 0);
    cr_assert_eq(qimu_wire_encode(&enc, 0x70, 0, body, sizeof body, out, sizeof out), 0);
    cr_assert_eq(qimu_wire_encode(&enc, 0x70, 0, body, QIMU_WIRE_MAX_BODY, out, sizeof out),
                 QIMU_WIRE_MAX_FRAME);
    /* Only the successful frame advanced the sequence. */
    cr_assert_eq(qimu_wire_encode_orientation(&enc, 0, &o, out, sizeof out),
                 QIMU_WIRE_ORIENTATION_FRAME_SIZE);
    qimu_wire_decoder dec;
    qimu_wire_frame fr;
    qimu_wire_decoder_init(&dec);
    cr_assert_eq(wire_feed(&dec, out, QIMU_WIRE_ORIENTATION_FRAME_SIZE, &fr), 1);
    cr_assert_eq(fr.header.seq, 1);
}

static uint32_t wire_rng(uint32_t *s)
{
    /* xorshift32 (Marsaglia, J. Stat. Softw. 8(14), 2003) */
    *s ^= *s << 13;
    *s ^= *s >> 17;
    *s ^= *s << 5;
    return *s;
}

Test(wire, every_body_length_and_zero_density_round_trips)
{
    uint32_t s = 12345;
    uint8_t body[QIMU_WIRE_MAX_BODY];
    uint8_t out[QIMU_WIRE_MAX_FRAME];
    qimu_wire_decoder dec;
    qimu_wire_frame fr;
    qimu_wire_decoder_init(&dec);
    for (size_t len = 0; len <= QIMU_WIRE_MAX_BODY; len++) {
        for (uint32_t zero_every = 1; zero_every < 300; zero_every += 37) {
            for (size_t i = 0; i < len; i++) {
                uint8_t b = (uint8_t)(wire_rng(&s) | 1u);
                body[i] = (wire_rng(&s) % zero_every) == 0 ? 0 : b;
            }
            qimu_wire_header h = {QIMU_WIRE_VERSION, 0x55, (uint16_t)dec.counters.frames, 7};
            size_t n = qimu_wire_encode_frame(&h, body, len, out, sizeof out);
            cr_assert_eq(n, QIMU_WIRE_FRAME_SIZE(len));
            cr_assert_eq(memchr(out, 0, n - 1), NULL, "a zero inside the frame");
            cr_assert_eq(wire_feed(&dec, out, n, &fr), 1, "len %zu", len);
            cr_assert_eq(fr.body_len, len);
            cr_assert_arr_eq(fr.body, body, len);
        }
    }
    cr_assert_eq(dec.counters.lost, 0);
}

/* Textbook references for the encoder's one-pass path: the bitwise CRC-32C (Williams, section
 * 9, reflected) and COBS written as Cheshire and Baker describe it, over a payload buffer. */
static uint32_t wire_ref_crc(const uint8_t *p, size_t n)
{
    uint32_t crc = QIMU_WIRE_CRC_INIT;
    for (size_t i = 0; i < n; i++) {
        crc ^= p[i];
        for (int k = 0; k < 8; k++) {
            crc = (crc >> 1) ^ ((crc & 1u) ? QIMU_WIRE_CRC_POLY_REFLECTED : 0u);
        }
    }
    return crc ^ QIMU_WIRE_CRC_XOROUT;
}

static size_t wire_ref_frame(const qimu_wire_header *h, const uint8_t *body, size_t len,
                             uint8_t *out)
{
    uint8_t pl[QIMU_WIRE_MAX_PAYLOAD];
    size_t n = QIMU_WIRE_HEADER_SIZE + len;
    pl[0] = h->version;
    pl[1] = h->type;
    pl[2] = (uint8_t)h->seq;
    pl[3] = (uint8_t)(h->seq >> 8);
    for (int k = 0; k < 4; k++) {
        pl[4 + k] = (uint8_t)(h->timestamp_us >> (8 * k));
    }
    memcpy(&pl[QIMU_WIRE_HEADER_SIZE], body, len);
    uint32_t crc = wire_ref_crc(pl, n);
    for (int k = 0; k < 4; k++) {
        pl[n++] = (uint8_t)(crc >> (8 * k));
    }
    size_t o = 1, code_at = 0;
    for (size_t i = 0; i < n; i++) {
        if (pl[i] == 0) {
            out[code_at] = (uint8_t)(o - code_at);
            code_at = o++;
        } else {
            out[o++] = pl[i];
        }
    }
    out[code_at] = (uint8_t)(o - code_at);
    out[o++] = 0;
    return o;
}

/* A random word whose bytes are zero with probability 1/zero_in. */
static uint32_t wire_rand_word(uint32_t *s, uint32_t zero_in)
{
    uint32_t v = 0;
    for (int k = 0; k < 4; k++) {
        uint32_t b = wire_rng(s) & 0xFFu;
        v |= (wire_rng(s) % zero_in == 0 ? 0u : b) << (8 * k);
    }
    return v;
}

Test(wire, one_pass_encoder_matches_the_textbook_frame)
{
    uint32_t s = 777;
    uint8_t body[QIMU_WIRE_MAX_BODY], out[QIMU_WIRE_MAX_FRAME], ref[QIMU_WIRE_MAX_FRAME];
    for (int round = 0; round < 3000; round++) {
        uint32_t zero_in = 1u + (uint32_t)round % 9u;
        size_t len = wire_rng(&s) % (QIMU_WIRE_MAX_BODY + 1u);
        for (size_t i = 0; i < len; i++) {
            body[i] = (uint8_t)wire_rand_word(&s, zero_in);
        }
        uint32_t hw = wire_rand_word(&s, zero_in);
        qimu_wire_header h = {(uint8_t)hw, (uint8_t)(hw >> 8), (uint16_t)(hw >> 16),
                              wire_rand_word(&s, zero_in)};
        size_t n = qimu_wire_encode_frame(&h, body, len, out, sizeof out);
        cr_assert_eq(n, wire_ref_frame(&h, body, len, ref));
        cr_assert_arr_eq(out, ref, n, "round %d: body of %zu bytes", round, len);
    }
}

/* The typed encoders build their frames from the fields: the same bytes as pack + encode. */
Test(wire, typed_encoders_match_pack_then_encode)
{
    uint32_t s = 4242;
    uint8_t out[QIMU_WIRE_MAX_FRAME], ref[QIMU_WIRE_MAX_FRAME], body[QIMU_WIRE_MAX_BODY];
    qimu_wire_encoder enc, enc_ref;
    qimu_wire_encoder_init(&enc);
    qimu_wire_encoder_init(&enc_ref);
    for (int round = 0; round < 2000; round++) {
        uint32_t z = 1u + (uint32_t)round % 7u;
        uint32_t t = wire_rand_word(&s, z);
        qimu_wire_orientation o;
        o.q.w = (int32_t)wire_rand_word(&s, z);
        o.q.x = (int32_t)wire_rand_word(&s, z);
        o.q.y = (int32_t)wire_rand_word(&s, z);
        o.q.z = (int32_t)wire_rand_word(&s, z);
        o.flags = (uint16_t)wire_rand_word(&s, z);
        size_t n = qimu_wire_encode_orientation(&enc, t, &o, out, sizeof out);
        qimu_wire_pack_orientation(&o, body);
        size_t nr = qimu_wire_encode(&enc_ref, QIMU_WIRE_TYPE_ORIENTATION, t, body,
                                     QIMU_WIRE_ORIENTATION_BODY_SIZE, ref, sizeof ref);
        cr_assert_eq(n, nr);
        cr_assert_arr_eq(out, ref, n, "orientation, round %d", round);

        qimu_wire_raw r;
        for (int k = 0; k < 3; k++) {
            r.gyro[k] = (int16_t)wire_rand_word(&s, z);
            r.accel[k] = (int16_t)wire_rand_word(&s, z);
            r.mag[k] = (int16_t)wire_rand_word(&s, z);
        }
        uint32_t bits[3];
        for (int k = 0; k < 3; k++) {
            bits[k] = wire_rand_word(&s, z);
        }
        memcpy(&r.gyro_scale_rad_s, &bits[0], 4);
        memcpy(&r.accel_scale_m_s2, &bits[1], 4);
        memcpy(&r.mag_scale_ut, &bits[2], 4);
        r.flags = (uint16_t)wire_rand_word(&s, z);
        n = qimu_wire_encode_raw(&enc, t, &r, out, sizeof out);
        qimu_wire_pack_raw(&r, body);
        nr = qimu_wire_encode(&enc_ref, QIMU_WIRE_TYPE_RAW, t, body, QIMU_WIRE_RAW_BODY_SIZE, ref,
                              sizeof ref);
        cr_assert_eq(n, nr);
        cr_assert_arr_eq(out, ref, n, "raw, round %d", round);
    }
    cr_assert_eq(enc.seq, enc_ref.seq);
}

Test(wire, line_mode_text)
{
    char out[QIMU_WIRE_LINE_MAX];
    qimu_wire_orientation m = {{759250125, 0, -1, -(1 << 30)}, 24};
    size_t n = qimu_wire_line_orientation(&m, out, sizeof out);
    const char *want = "w:0.707107 x:0.000000 y:0.000000 z:-1.000000 flags:24\r\n";
    cr_assert_eq(n, strlen(want));
    cr_assert_arr_eq(out, want, n);
    qimu_wire_orientation ext = {{INT32_MIN, INT32_MAX, 537, -537}, 65535};
    n = qimu_wire_line_orientation(&ext, out, sizeof out);
    want = "w:-2.000000 x:2.000000 y:0.000001 z:-0.000001 flags:65535\r\n";
    cr_assert_eq(n, strlen(want), "%.*s", (int)n, out);
    cr_assert_arr_eq(out, want, n);
    cr_assert_eq(qimu_wire_line_orientation(&m, out, QIMU_WIRE_LINE_MAX - 1), 0);
}

/* --- Resynchronization and counters under injected damage ------------------------------------ */

#define WIRE_STREAM_FRAMES 2000
#define WIRE_STREAM_CAP    (WIRE_STREAM_FRAMES * (QIMU_WIRE_ORIENTATION_FRAME_SIZE + 16))

typedef struct {
    uint8_t data[WIRE_STREAM_CAP];
    size_t len;
    uint8_t intact[WIRE_STREAM_FRAMES]; /* expected to arrive */
    uint32_t expect_rejected;
} wire_stream;

static void wire_put(wire_stream *st, const uint8_t *p, size_t n)
{
    cr_assert_leq(st->len + n, sizeof st->data);
    memcpy(&st->data[st->len], p, n);
    st->len += n;
}

/* Damage kinds: 0 bit flip (result non-zero), 1 dropped byte, 2 inserted non-zero byte,
 * 3 garbage burst before the frame (no zero in it), 4 dropped delimiter (two frames merge). */
static void wire_make_stream(wire_stream *st, uint32_t seed)
{
    uint32_t s = seed;
    qimu_wire_encoder enc;
    qimu_wire_encoder_init(&enc);
    memset(st, 0, sizeof *st);
    for (int k = 0; k < WIRE_STREAM_FRAMES; k++) {
        uint8_t fr[QIMU_WIRE_MAX_FRAME];
        qimu_wire_orientation o = {
            {(int32_t)wire_rng(&s), (int32_t)wire_rng(&s), 0, (int32_t)(wire_rng(&s) & 0xFFFF00u)},
            (uint16_t)k};
        size_t n = qimu_wire_encode_orientation(&enc, (uint32_t)k * 1000u, &o, fr, sizeof fr);
        st->intact[k] = 1;
        if (k % 10 != 5 || k == WIRE_STREAM_FRAMES - 1) {
            wire_put(st, fr, n);
            continue;
        }
        uint32_t kind = wire_rng(&s) % 5u;
        size_t at = wire_rng(&s) % (n - 1); /* never the delimiter, except kind 4 */
        uint8_t g[12];
        st->intact[k] = 0;
        st->expect_rejected++;
        switch (kind) {
        case 0: {
            /* A flip that would make the byte zero splits the frame in two: take the next bit. */
            uint8_t bit = (uint8_t)(1u << (wire_rng(&s) % 8u));
            if ((fr[at] ^ bit) == 0u) {
                bit = (uint8_t)(bit == 0x80u ? 0x01u : (unsigned)bit << 1);
            }
            fr[at] ^= bit;
            wire_put(st, fr, n);
            break;
        }
        case 1:
            wire_put(st, fr, at);
            wire_put(st, &fr[at + 1], n - at - 1);
            break;
        case 2:
            wire_put(st, fr, at);
            wire_put(st, (const uint8_t[]){(uint8_t)(wire_rng(&s) | 1u)}, 1);
            wire_put(st, &fr[at], n - at);
            break;
        case 3:
            for (size_t i = 0; i < sizeof g; i++) {
                g[i] = (uint8_t)(wire_rng(&s) | 0x10u);
            }
            wire_put(st, g, 1 + wire_rng(&s) % sizeof g);
            wire_put(st, fr, n);
            break;
        default:
            /* This frame without its delimiter swallows the next one too. */
            wire_put(st, fr, n - 1);
            k++;
            n = qimu_wire_encode_orientation(&enc, (uint32_t)k * 1000u, &o, fr, sizeof fr);
            st->intact[k] = 0;
            wire_put(st, fr, n);
            break;
        }
    }
}

Test(wire, damage_is_counted_and_every_intact_frame_recovered)
{
    static wire_stream st;
    for (uint32_t seed = 1; seed <= 5; seed++) {
        wire_make_stream(&st, seed);
        qimu_wire_decoder dec;
        qimu_wire_frame fr;
        int next = 0;
        uint32_t intact = 0;
        qimu_wire_decoder_init(&dec);
        for (int k = 0; k < WIRE_STREAM_FRAMES; k++) {
            intact += st.intact[k];
        }
        for (size_t i = 0; i < st.len; i++) {
            if (!qimu_wire_decoder_push(&dec, st.data[i], &fr)) {
                continue;
            }
            while (next < WIRE_STREAM_FRAMES && !st.intact[next]) {
                next++;
            }
            cr_assert_lt(next, WIRE_STREAM_FRAMES, "a frame beyond the sent ones accepted");
            cr_assert_eq(fr.header.seq, (uint16_t)next, "seed %u: got seq %u, want %d", seed,
                         fr.header.seq, next);
            qimu_wire_orientation o;
            cr_assert(qimu_wire_parse_orientation(&fr, &o));
            cr_assert_eq(o.flags, (uint16_t)next);
            next++;
        }
        const qimu_wire_counters *c = &dec.counters;
        uint32_t rejected = c->crc_errors + c->framing_errors + c->oversize + c->too_short +
                            c->malformed + c->bad_version;
        cr_assert_eq(c->frames, intact, "seed %u", seed);
        cr_assert_eq(c->lost, WIRE_STREAM_FRAMES - intact, "seed %u", seed);
        cr_assert_eq(rejected, st.expect_rejected, "seed %u", seed);
    }
}

/* Feeds one identity orientation frame; returns the number of frames it completed. */
static int wire_feed_identity(qimu_wire_decoder *dec)
{
    uint8_t out[QIMU_WIRE_MAX_FRAME];
    qimu_wire_encoder enc;
    qimu_wire_frame fr;
    qimu_wire_orientation o = {{1 << 30, 0, 0, 0}, 0};
    qimu_wire_encoder_init(&enc);
    size_t n = qimu_wire_encode_orientation(&enc, 0, &o, out, sizeof out);
    return wire_feed(dec, out, n, &fr);
}

Test(wire, garbage_with_zeros_then_frames_resynchronizes)
{
    uint32_t s = 99;
    qimu_wire_decoder dec;
    qimu_wire_frame fr;
    qimu_wire_decoder_init(&dec);
    for (int i = 0; i < 100000; i++) {
        uint8_t b = (uint8_t)wire_rng(&s);
        cr_assert_eq(qimu_wire_decoder_push(&dec, b, &fr), 0, "garbage accepted at %d", i);
    }
    /* The first frame after garbage may be swallowed by it; a leading delimiter prevents it. */
    cr_assert_eq(qimu_wire_decoder_push(&dec, 0, &fr), 0);
    cr_assert_eq(wire_feed_identity(&dec), 1);
    cr_assert_gt(dec.counters.crc_errors + dec.counters.framing_errors, 0);
    cr_assert_eq(dec.counters.frames, 1);
}

Test(wire, oversize_run_is_counted_once_and_recovered)
{
    qimu_wire_decoder dec;
    qimu_wire_frame fr;
    qimu_wire_decoder_init(&dec);
    for (int i = 0; i < 5000; i++) {
        cr_assert_eq(qimu_wire_decoder_push(&dec, 0xFF, &fr), 0);
    }
    cr_assert_eq(qimu_wire_decoder_push(&dec, 0, &fr), 0);
    cr_assert_eq(dec.counters.oversize, 1);
    cr_assert_eq(wire_feed_identity(&dec), 1);
}

Test(wire, lost_frames_from_sequence_gaps)
{
    uint8_t out[QIMU_WIRE_MAX_FRAME];
    qimu_wire_decoder dec;
    qimu_wire_frame fr;
    qimu_wire_orientation o = {{1 << 30, 0, 0, 0}, 0};
    uint8_t body[QIMU_WIRE_ORIENTATION_BODY_SIZE];
    const uint16_t seqs[] = {65530, 65531, 65535, 2, 3};
    qimu_wire_pack_orientation(&o, body);
    qimu_wire_decoder_init(&dec);
    for (size_t i = 0; i < sizeof seqs / sizeof seqs[0]; i++) {
        qimu_wire_header h = {QIMU_WIRE_VERSION, QIMU_WIRE_TYPE_ORIENTATION, seqs[i], 0};
        size_t n = qimu_wire_encode_frame(&h, body, sizeof body, out, sizeof out);
        cr_assert_eq(wire_feed(&dec, out, n, &fr), 1);
    }
    cr_assert_eq(dec.counters.lost, 3u + 2u); /* 65532..65534, then 0 and 1 across the wrap */
}

Test(wire, longer_body_of_known_type_is_accepted)
{
    uint8_t out[QIMU_WIRE_MAX_FRAME];
    uint8_t body[QIMU_WIRE_ORIENTATION_BODY_SIZE + 6];
    qimu_wire_orientation o = {{1 << 30, 5, -5, 0}, 3}, got;
    qimu_wire_decoder dec;
    qimu_wire_frame fr;
    qimu_wire_encoder enc;
    memset(body, 0xAB, sizeof body);
    qimu_wire_pack_orientation(&o, body);
    qimu_wire_encoder_init(&enc);
    qimu_wire_decoder_init(&dec);
    size_t n =
        qimu_wire_encode(&enc, QIMU_WIRE_TYPE_ORIENTATION, 0, body, sizeof body, out, sizeof out);
    cr_assert_eq(wire_feed(&dec, out, n, &fr), 1);
    cr_assert(qimu_wire_parse_orientation(&fr, &got));
    cr_assert_eq(got.q.x, 5);
    cr_assert_eq(got.flags, 3);
}
