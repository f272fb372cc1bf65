/* Framing of the relaytune serial protocol: COBS byte stuffing and CRC-16/CCITT-FALSE.
 *
 * A frame on the wire is COBS(payload || crc16_le(payload)) followed by one 0x00 byte.
 * COBS removes every 0x00 from the encoded bytes, so 0x00 only ever marks the end of a
 * frame: after a lost or corrupted byte the receiver drops what it has and starts again at
 * the next 0x00. The CRC (poly 0x1021, init 0xFFFF, no reflection, no final xor; check
 * value 0x29B1 for "123456789") catches the corruption COBS cannot see.
 *
 * No dynamic allocation: the decoder works in a buffer owned by its caller.
 */
#ifndef RT_FRAME_H
#define RT_FRAME_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Largest payload (type byte included) either side sends. */
#define RT_MAX_PAYLOAD 64u
/* Largest encoded frame: payload + 2 CRC bytes + 1 COBS overhead byte + 0x00 delimiter. */
#define RT_MAX_FRAME (RT_MAX_PAYLOAD + 4u)

uint16_t rt_crc16(const uint8_t *data, size_t n);
uint16_t rt_crc16_update(uint16_t crc, uint8_t byte);

/* Encode `n` payload bytes (n <= RT_MAX_PAYLOAD) into `out` (RT_MAX_FRAME bytes): COBS of
 * payload + CRC, then the 0x00 delimiter. Returns the number of bytes written, 0 if n is
 * too large. */
size_t rt_frame_encode(const uint8_t *payload, size_t n, uint8_t *out);

/* Incremental decoder: feed bytes one at a time. */
typedef struct {
    uint8_t buf[RT_MAX_FRAME];
    uint8_t len;      /* encoded bytes collected since the last delimiter */
    uint8_t overflow; /* the current frame is longer than any valid one: drop it */
} rt_decoder_t;

enum {
    RT_DECODE_MORE = 0,    /* byte consumed, frame not complete */
    RT_DECODE_FRAME = 1,   /* a valid frame: payload in dec->buf[0 .. *n) */
    RT_DECODE_ERROR = 2,   /* a delimiter ended an invalid frame (bad COBS, CRC or length) */
    RT_DECODE_EMPTY = 3    /* a delimiter with nothing before it (idle or resync filler) */
};

void rt_decoder_init(rt_decoder_t *dec);
/* Returns one of RT_DECODE_*. On RT_DECODE_FRAME, *n is the payload length (CRC removed);
 * the payload stays valid until the next call. */
int rt_decoder_push(rt_decoder_t *dec, uint8_t byte, size_t *n);

#ifdef __cplusplus
}
#endif

#endif
