/* Framing: CRC known answers, COBS structure, the shared vectors, resynchronisation. */
#include <string.h>

#include "rt_frame.h"
#include "rt_test.h"

static void crc_known_answers(void)
{
    /* CRC-16/CCITT-FALSE check value from the CRC catalogue */
    CHECK_EQ(rt_crc16((const uint8_t *)"123456789", 9), 0x29B1);
    CHECK_EQ(rt_crc16((const uint8_t *)"", 0), 0xFFFF);
}

static void cobs_structure(void)
{
    /* 11 22 00 33 + CRC: groups [11 22] then [33 c0 c1] (when the CRC has no zero byte) */
    const uint8_t p[4] = {0x11, 0x22, 0x00, 0x33};
    uint8_t out[RT_MAX_FRAME];
    uint16_t crc = rt_crc16(p, 4);
    size_t n = rt_frame_encode(p, 4, out);
    CHECK((crc & 0xFF) != 0 && (crc >> 8) != 0);
    CHECK_EQ(n, 8);
    CHECK_EQ(out[0], 3);
    CHECK_EQ(out[1], 0x11);
    CHECK_EQ(out[2], 0x22);
    CHECK_EQ(out[3], 4);
    CHECK_EQ(out[4], 0x33);
    CHECK_EQ(out[5], crc & 0xFF);
    CHECK_EQ(out[6], crc >> 8);
    CHECK_EQ(out[7], 0);
    /* no zero inside any encoded frame, whatever the payload */
    {
        uint8_t zeros[RT_MAX_PAYLOAD];
        size_t i, m;
        memset(zeros, 0, sizeof zeros);
        m = rt_frame_encode(zeros, sizeof zeros, out);
        CHECK_EQ(m, RT_MAX_FRAME);
        for (i = 0; i + 1 < m; i++) {
            CHECK(out[i] != 0);
        }
        CHECK_EQ(rt_frame_encode(zeros, RT_MAX_PAYLOAD + 1, out), 0);
    }
}

static int decode_all(rt_decoder_t *d, const uint8_t *b, size_t n, uint8_t *payload, size_t *len,
                      int *errors)
{
    size_t i, m = 0;
    int frames = 0;
    for (i = 0; i < n; i++) {
        int r = rt_decoder_push(d, b[i], &m);
        if (r == RT_DECODE_FRAME) {
            memcpy(payload, d->buf, m);
            *len = m;
            frames++;
        } else if (r == RT_DECODE_ERROR) {
            (*errors)++;
        }
    }
    return frames;
}

static void vectors(const rt_vectors_t *v)
{
    int i, seen = 0;
    for (i = 0; i < v->n; i++) {
        const rt_vec_line_t *l = &v->line[i];
        uint8_t payload[RT_MAX_PAYLOAD + 1], frame[RT_MAX_FRAME + 1], out[RT_MAX_FRAME];
        uint8_t back[RT_MAX_FRAME];
        int np, nf, errors = 0;
        size_t n, len = 0;
        rt_decoder_t d;
        if (l->n != 3 || strcmp(l->field[0], "frame") != 0) {
            continue;
        }
        seen++;
        np = rt_hex(l->field[1], payload, sizeof payload);
        nf = rt_hex(l->field[2], frame, sizeof frame);
        CHECK(np > 0 && nf > 0);
        n = rt_frame_encode(payload, (size_t)np, out);
        CHECK_EQ(n, nf);
        CHECK(n == (size_t)nf && memcmp(out, frame, n) == 0);
        rt_decoder_init(&d);
        CHECK_EQ(decode_all(&d, frame, (size_t)nf, back, &len, &errors), 1);
        CHECK_EQ(errors, 0);
        CHECK(len == (size_t)np && memcmp(back, payload, len) == 0);
    }
    CHECK(seen >= 8);
}

static void resync(void)
{
    const uint8_t a[3] = {0x05, 0x01, 0x00}, b[2] = {0x05, 0x02};
    uint8_t fa[RT_MAX_FRAME], fb[RT_MAX_FRAME], stream[4 * RT_MAX_FRAME], got[RT_MAX_FRAME];
    size_t na = rt_frame_encode(a, 3, fa), nb = rt_frame_encode(b, 2, fb), len = 0, k;
    int errors = 0;
    rt_decoder_t d;

    /* a corrupted byte: that frame is an error, the next one decodes */
    rt_decoder_init(&d);
    memcpy(stream, fa, na);
    stream[1] ^= 0x40;
    memcpy(stream + na, fb, nb);
    CHECK_EQ(decode_all(&d, stream, na + nb, got, &len, &errors), 1);
    CHECK_EQ(errors, 1);
    CHECK(len == 2 && memcmp(got, b, 2) == 0);

    /* a lost delimiter merges two frames into one error; the third frame decodes */
    rt_decoder_init(&d);
    errors = 0;
    memcpy(stream, fa, na - 1);
    memcpy(stream + na - 1, fa, na);
    memcpy(stream + 2 * na - 1, fb, nb);
    CHECK_EQ(decode_all(&d, stream, 2 * na - 1 + nb, got, &len, &errors), 1);
    CHECK_EQ(errors, 1);
    CHECK(len == 2 && memcmp(got, b, 2) == 0);

    /* a dropped byte inside a frame */
    rt_decoder_init(&d);
    errors = 0;
    memcpy(stream, fa, 2);
    memcpy(stream + 2, fa + 3, na - 3);
    memcpy(stream + na - 1, fb, nb);
    CHECK_EQ(decode_all(&d, stream, na - 1 + nb, got, &len, &errors), 1);
    CHECK_EQ(errors, 1);

    /* garbage longer than any frame, without a delimiter, then a good frame */
    rt_decoder_init(&d);
    errors = 0;
    for (k = 0; k < 3 * RT_MAX_FRAME; k++) {
        stream[k] = (uint8_t)(0x11 + k % 7);
    }
    stream[k++] = 0;
    memcpy(stream + k, fb, nb);
    CHECK_EQ(decode_all(&d, stream, k + nb, got, &len, &errors), 1);
    CHECK_EQ(errors, 1);
    CHECK(len == 2 && memcmp(got, b, 2) == 0);

    /* idle delimiters are neither frames nor errors */
    {
        size_t m;
        rt_decoder_init(&d);
        CHECK_EQ(rt_decoder_push(&d, 0, &m), RT_DECODE_EMPTY);
        CHECK_EQ(rt_decoder_push(&d, 0, &m), RT_DECODE_EMPTY);
    }
}

void test_frame(const rt_vectors_t *v)
{
    crc_known_answers();
    cobs_structure();
    vectors(v);
    resync();
}
