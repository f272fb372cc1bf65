/* Message layout of the relaytune serial protocol, version 1 (docs/protocol.md).
 *
 * Every payload starts with its type byte; multi-byte fields are little-endian; f32 is an
 * IEEE-754 single (avr-gcc's float is one). Host -> board types are 0x01..0x7F, board -> host
 * types 0x81..0xFF. Offsets below count from the type byte.
 */
#ifndef RT_WIRE_H
#define RT_WIRE_H

#include <stdint.h>
#include <string.h>

#ifndef RT_PROTOCOL_VERSION
#define RT_PROTOCOL_VERSION 1
#endif
#define RT_FIRMWARE_MAJOR 1
#define RT_FIRMWARE_MINOR 0
#define RT_FIRMWARE_PATCH 0

/* host -> board */
enum {
    RT_MSG_HELLO = 0x01,      /* tag, host_version                                  */
    RT_MSG_CONFIGURE = 0x02,  /* tag, configuration (offsets RT_CFG_*)              */
    RT_MSG_START = 0x03,      /* tag                                                 */
    RT_MSG_STOP = 0x04,       /* tag                                                 */
    RT_MSG_STATUS = 0x05,     /* tag; also the keep-alive of the lost-host watchdog  */
    RT_MSG_SET_OUTPUT = 0x06, /* tag, u16 output (mode host)                         */
    RT_MSG_RESEND = 0x07,     /* tag, u32 first sample, u16 count                    */
    RT_MSG_PID = 0x08         /* tag, f32 kp, ki, kd, tf, tt (counts, seconds)       */
};

/* board -> host */
enum {
    RT_MSG_HELLO_ACK = 0x81,
    RT_MSG_ACK = 0x82,        /* tag, command type                                   */
    RT_MSG_NAK = 0x83,        /* tag, command type, error, field offset              */
    RT_MSG_SAMPLES = 0x84,    /* u32 first sample, u8 n, n x (u16 u, u16 y)          */
    RT_MSG_EVENT = 0x85,      /* u8 kind, u32 sample, i32 a, i32 b                   */
    RT_MSG_STATUSREPLY = 0x86
};

/* CONFIGURE payload offsets (RT_CFG_LEN bytes with the type byte) */
enum {
    RT_CFG_MODE = 2,           /* u8: RT_MODE_*                                       */
    RT_CFG_FLAGS = 3,          /* u8: RT_FLAG_*                                       */
    RT_CFG_PERIOD = 4,         /* u32 sample period, microseconds                     */
    RT_CFG_SETPOINT = 8,       /* i32 setpoint, 1/256 count of y                      */
    RT_CFG_HYSTERESIS = 12,    /* i32 hysteresis half-width, 1/256 count of y (>= 0)  */
    RT_CFG_OUT_HIGH = 16,      /* u16 relay output when on                            */
    RT_CFG_OUT_LOW = 18,       /* u16 relay output when off                           */
    RT_CFG_OUT_MIN = 20,       /* u16 output bounds (clamp of relay + PID)            */
    RT_CFG_OUT_MAX = 22,
    RT_CFG_SAFE = 24,          /* u16 output of the safe state                        */
    RT_CFG_PV_MIN = 26,        /* u16 process-value bounds (trip outside)             */
    RT_CFG_PV_MAX = 28,
    RT_CFG_MAX_SAMPLES = 30,   /* u32 maximum test length in samples, 0 = none        */
    RT_CFG_REST = 34,          /* u32 samples at the safe output before the relay     */
    RT_CFG_HOST_TIMEOUT = 38,  /* u32 samples without a valid host frame, 0 = off     */
    RT_CFG_WATCH = 42,         /* u32 samples for y to respond to a switch, 0 = off   */
    RT_CFG_WATCH_DELTA = 46,   /* u16 response y must show, counts                    */
    RT_CFG_CYCLE_TIMEOUT = 48, /* u32 samples without a switch, 0 = off               */
    RT_CFG_SATURATION = 52,    /* u16 samples of y at 0 or full scale, 0 = off        */
    RT_CFG_U_MID = 54,         /* u16 level separating low/high u (logger, host)      */
    RT_CFG_SAMPLES_PER_FRAME = 56, /* u8 1..RT_MAX_BATCH                              */
    RT_CFG_FROZEN = 57,        /* u16 samples of an unchanged y code, 0 = off         */
    RT_CFG_LEN = 59
};

enum { RT_MODE_RELAY = 0, RT_MODE_ONLINE = 1, RT_MODE_LOGGER = 2, RT_MODE_HOST = 3 };
enum { RT_FLAG_SETPOINT_FROM_FIRST = 0x01, RT_FLAG_REVERSE = 0x02 };

enum { RT_STATE_IDLE = 0, RT_STATE_READY = 1, RT_STATE_RUNNING = 2, RT_STATE_DONE = 3 };

/* why a run ended (EVENT DONE / LIMIT, STATUS) */
enum {
    RT_REASON_NONE = 0,
    RT_REASON_HOST_STOP = 1,
    RT_REASON_MAX_TIME = 2,
    RT_REASON_PV_HIGH = 3,
    RT_REASON_PV_LOW = 4,
    RT_REASON_HOST_LOST = 5,
    RT_REASON_STUCK = 6,
    RT_REASON_RUNAWAY = 7,
    RT_REASON_SATURATED = 8,
    RT_REASON_NO_SWITCH = 9,
    RT_REASON_OVERRUN = 10,
    RT_REASON_FROZEN = 11
};

enum { RT_EVENT_STARTED = 1, RT_EVENT_SWITCH = 2, RT_EVENT_LIMIT = 3, RT_EVENT_DONE = 4 };

/* NAK error codes */
enum {
    RT_ERR_LENGTH = 1,
    RT_ERR_MODE = 2,
    RT_ERR_PERIOD = 3,
    RT_ERR_LEVELS = 4,
    RT_ERR_LIMITS = 5,
    RT_ERR_BUSY = 6,
    RT_ERR_NOT_CONFIGURED = 7,
    RT_ERR_UNKNOWN = 8,
    RT_ERR_GONE = 9,
    RT_ERR_VALUE = 10,
    RT_ERR_STATE = 11
};

/* feature bits of HELLO_ACK */
enum { RT_FEAT_PID = 0x01, RT_FEAT_LOGGER = 0x02, RT_FEAT_HOST = 0x04, RT_FEAT_RESEND = 0x08 };

#define RT_MAX_BATCH 8u
#define RT_BOARD_NAME_LEN 12u
#define RT_HELLO_ACK_LEN 61u
#define RT_STATUS_LEN 23u
#define RT_EVENT_LEN 14u
#define RT_PID_LEN 22u

static inline void rt_put16(uint8_t *p, uint16_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
}

static inline void rt_put32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
    p[2] = (uint8_t)(v >> 16);
    p[3] = (uint8_t)(v >> 24);
}

static inline uint16_t rt_get16(const uint8_t *p)
{
    return (uint16_t)(p[0] | ((uint16_t)p[1] << 8));
}

static inline uint32_t rt_get32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) |
           ((uint32_t)p[3] << 24);
}

/* both supported compilers store float as a little-endian IEEE single */
static inline void rt_putf(uint8_t *p, float v)
{
    uint32_t bits;
    memcpy(&bits, &v, sizeof bits);
    rt_put32(p, bits);
}

static inline float rt_getf(const uint8_t *p)
{
    uint32_t bits = rt_get32(p);
    float v;
    memcpy(&v, &bits, sizeof v);
    return v;
}

#endif
