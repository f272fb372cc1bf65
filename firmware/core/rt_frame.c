/* COBS + CRC-16/CCITT-FALSE framing (see rt_frame.h). */
#include "rt_frame.h"

/* Nibble table of the CRC: 32 bytes of flash instead of 512, two lookups per byte. */
static const uint16_t crc_nibble[16] = {
    0x0000, 0x1021, 0x2042, 0x3063, 0x4084, 0x50A5, 0x60C6, 0x70E7,
    0x8108, 0x9129, 0xA14A, 0xB16B, 0xC18C, 0xD1AD, 0xE1CE, 0xF1EF,
};

uint16_t rt_crc16_update(uint16_t crc, uint8_t byte)
{
    crc = (uint16_t)((crc << 4) ^ crc_nibble[((crc >> 12) ^ (byte >> 4)) & 0x0F]);
    crc = (uint16_t)((crc << 4) ^ crc_nibble[((crc >> 12) ^ (byte & 0x0F)) & 0x0F]);
    return crc;
}

uint16_t rt_crc16(const uint8_t *data, size_t n)
{
    uint16_t crc = 0xFFFF;
    size_t i;
    for (i = 0; i < n; i++) {
        crc = rt_crc16_update(crc, data[i]);
    }
    return crc;
}

size_t rt_frame_encode(const uint8_t *payload, size_t n, uint8_t *out)
{
    uint16_t crc;
    size_t code_at = 0, w = 1, i;
    uint8_t code = 1;
    uint8_t tail[2];

    if (n > RT_MAX_PAYLOAD) {
        return 0;
    }
    crc = rt_crc16(payload, n);
    tail[0] = (uint8_t)(crc & 0xFF);
    tail[1] = (uint8_t)(crc >> 8);
    /* Frames are shorter than 254 bytes, so a code byte never reaches 0xFF and every group
     * ends at a zero or at the end of the data. */
    for (i = 0; i < n + 2; i++) {
        uint8_t b = i < n ? payload[i] : tail[i - n];
        if (b == 0) {
            out[code_at] = code;
            code_at = w++;
            code = 1;
        } else {
            out[w++] = b;
            code++;
        }
    }
    out[code_at] = code;
    out[w++] = 0x00;
    return w;
}

void rt_decoder_init(rt_decoder_t *dec)
{
    dec->len = 0;
    dec->overflow = 0;
}

/* Decode dec->buf[0 .. len) in place; returns the decoded length or -1 on bad COBS. */
static int cobs_decode_in_place(uint8_t *buf, size_t len)
{
    size_t r = 0, w = 0;
    while (r < len) {
        uint8_t code = buf[r++];
        uint8_t k;
        if (code == 0) {
            return -1;
        }
        for (k = 1; k < code; k++) {
            if (r >= len) {
                return -1;
            }
            buf[w++] = buf[r++];
        }
        if (code != 0xFF && r < len) {
            buf[w++] = 0;
        }
    }
    return (int)w;
}

int rt_decoder_push(rt_decoder_t *dec, uint8_t byte, size_t *n)
{
    int m;
    if (byte != 0x00) {
        if (dec->len >= sizeof dec->buf) {
            dec->overflow = 1;
        } else {
            dec->buf[dec->len++] = byte;
        }
        return RT_DECODE_MORE;
    }
    if (dec->len == 0 && !dec->overflow) {
        return RT_DECODE_EMPTY;
    }
    if (dec->overflow) {
        rt_decoder_init(dec);
        return RT_DECODE_ERROR;
    }
    m = cobs_decode_in_place(dec->buf, dec->len);
    dec->len = 0;
    /* a payload has at least its type byte, then the two CRC bytes */
    if (m < 3 || rt_crc16(dec->buf, (size_t)m - 2) !=
                     (uint16_t)(dec->buf[m - 2] | ((uint16_t)dec->buf[m - 1] << 8))) {
        return RT_DECODE_ERROR;
    }
    *n = (size_t)m - 2;
    return RT_DECODE_FRAME;
}
