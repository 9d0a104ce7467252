/* SPDX-License-Identifier: MIT */
/*
 * libFuzzer target for the wire decoder (`make fuzz`). Any byte string is fed to the decoder;
 * beyond "no crash, no hang, no sanitizer report" it checks that an accepted frame is exactly
 * what the encoder writes for its header and body (so nothing but a valid frame is accepted),
 * and that every run of bytes between delimiters is either accepted or counted.
 */
#include <stdlib.h>
#include <string.h>

#include "qimu/wire.h"

static uint32_t fuzz_rejected(const qimu_wire_counters *c)
{
    return c->crc_errors + c->framing_errors + c->oversize + c->too_short + c->bad_version +
           c->malformed;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    qimu_wire_decoder dec;
    qimu_wire_frame fr;
    size_t run_start = 0;
    uint32_t runs = 0;
    qimu_wire_decoder_init(&dec);
    for (size_t i = 0; i < size; i++) {
        int got = qimu_wire_decoder_push(&dec, data[i], &fr);
        if (data[i] != 0) {
            if (got) {
                abort(); /* a frame can only end at a delimiter */
            }
            continue;
        }
        if (i > run_start) {
            runs++;
        }
        if (got) {
            uint8_t again[QIMU_WIRE_MAX_FRAME];
            size_t n =
                qimu_wire_encode_frame(&fr.header, fr.body, fr.body_len, again, sizeof again);
            if (n != i + 1 - run_start || memcmp(again, &data[run_start], n) != 0) {
                abort(); /* accepted bytes that the encoder would not have sent */
            }
            qimu_wire_orientation o;
            qimu_wire_raw r;
            qimu_wire_status s;
            qimu_wire_device_info d;
            qimu_wire_internals in;
            (void)qimu_wire_parse_orientation(&fr, &o);
            (void)qimu_wire_parse_raw(&fr, &r);
            (void)qimu_wire_parse_status(&fr, &s);
            (void)qimu_wire_parse_device_info(&fr, &d);
            (void)qimu_wire_parse_internals(&fr, &in);
        }
        run_start = i + 1;
    }
    if (size - run_start > QIMU_WIRE_MAX_FRAME - 1u) {
        runs++; /* an unfinished run is counted as oversize as soon as it is too long */
    }
    if (dec.counters.frames + fuzz_rejected(&dec.counters) != runs) {
        abort(); /* a non-empty run was neither accepted nor counted */
    }
    return 0;
}
