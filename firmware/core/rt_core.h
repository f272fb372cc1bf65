/* The relaytune firmware core: relay test, online PID, logger, limits and the protocol.
 *
 * Portable C99, no dynamic allocation, no globals: everything lives in one rt_core_t the
 * board owns. A board calls, from its main loop (never from two contexts at once, except
 * rt_tx_pop, which a UART interrupt may call while the main loop runs the rest):
 *
 *   rt_init(core, board)            once
 *   rt_rx_byte(core, byte)          for every received byte
 *   out = rt_tick(core, y, u)       once per sample period, with the two ADC readings;
 *                                   apply `out` to the actuator at once
 *   rt_tx_pop(core, &byte)          to fetch bytes to send (from the UART interrupt)
 *   rt_overrun(core)                when the board missed a sample tick
 *
 * Number formats: samples are unsigned counts (ADC codes, output codes); thresholds are
 * 1/256 count (so the host's setpoint and hysteresis are not rounded to whole ADC steps);
 * durations are counted in samples; the optional PID runs in IEEE-754 single precision.
 */
#ifndef RT_CORE_H
#define RT_CORE_H

#include <stddef.h>
#include <stdint.h>

#include "rt_frame.h"
#include "rt_wire.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Samples kept for RESEND; a power of two. 128 fits the ATmega328P's 2 KB of RAM. */
#ifndef RT_HISTORY
#define RT_HISTORY 128u
#endif
/* Transmit queue; 256 so that its uint8_t indices wrap by themselves and are read
 * atomically by an 8-bit UART interrupt. */
#define RT_TX_SIZE 256u

typedef struct rt_board {
    char name[RT_BOARD_NAME_LEN]; /* NUL-padded, not necessarily terminated           */
    uint16_t y_max;               /* full-scale code of the y ADC channel             */
    uint16_t u_adc_max;           /* full-scale code of the u ADC channel (logger)    */
    uint16_t out_max;             /* largest output code                              */
    uint16_t safe_default;        /* output before any configuration                  */
    uint32_t min_period_us, max_period_us;
    uint8_t features;             /* RT_FEAT_*                                        */
    /* counts -> volts (or the emulator's plant units): value = offset + scale * count */
    float y_scale, y_offset, out_scale, out_offset, ua_scale, ua_offset;
    /* program the sample timer; return 0 when the period cannot be made exactly */
    int (*set_period)(uint32_t period_us, void *ctx);
    void *ctx;
} rt_board_t;

typedef struct {
    uint8_t mode, flags, samples_per_frame;
    uint32_t period_us;
    int32_t setpoint_q8, hysteresis_q8;
    uint16_t out_high, out_low, out_min, out_max, safe, pv_min, pv_max;
    uint32_t max_samples, rest, host_timeout, watch, cycle_timeout;
    uint16_t watch_delta, saturation, u_mid, frozen;
} rt_config_t;

typedef struct {
    float kp, ki, kd, tf, tt;   /* configured, in counts and seconds               */
    float kid, dt, aw;          /* per-sample constants                            */
    float i_term, d_term, y_prev;
    uint8_t set;
} rt_pid_t;

typedef struct rt_core {
    const rt_board_t *board;
    rt_config_t cfg;
    rt_pid_t pid;
    rt_decoder_t dec;
    uint8_t state, reason, configured;
    uint8_t relay_high, edge_high;
    uint8_t last_tag, last_cmd, last_err, last_field;
    uint16_t output, last_y, last_u, host_output;
    uint32_t seq;            /* samples produced since START                       */
    uint32_t silent;         /* samples since the last valid host frame            */
    uint32_t since_switch;   /* samples since the last switch                      */
    uint32_t watch_start;
    int32_t limit_value;
    uint16_t watch_ref, watch_worst, watch_best, sat_count, frozen_count, prev_y;
    uint8_t watch_ok;        /* y has responded to the last switch                 */
    int8_t watch_dir;        /* expected direction of y after the switch, 0 = idle */
    uint8_t batch_n;
    uint32_t batch_seq;
    uint16_t batch[RT_MAX_BATCH][2];
    uint16_t history[RT_HISTORY][2];
    uint16_t rx_errors, tx_dropped;
    volatile uint8_t tx_head, tx_tail;
    uint8_t tx[RT_TX_SIZE];
} rt_core_t;

void rt_init(rt_core_t *c, const rt_board_t *board);
void rt_rx_byte(rt_core_t *c, uint8_t byte);
uint16_t rt_tick(rt_core_t *c, uint16_t y, uint16_t u);
void rt_overrun(rt_core_t *c);

/* Pop one queued byte; returns 0 when the queue is empty. Safe to call from an interrupt
 * while the main loop queues (single producer, single consumer). */
static inline int rt_tx_pop(rt_core_t *c, uint8_t *byte)
{
    uint8_t t = c->tx_tail;
    if (t == c->tx_head) {
        return 0;
    }
    *byte = c->tx[t];
    c->tx_tail = (uint8_t)(t + 1u);
    return 1;
}

static inline int rt_tx_pending(const rt_core_t *c)
{
    return c->tx_head != c->tx_tail;
}

/* Accessors for boards and the emulator. */
size_t rt_core_size(void);
size_t rt_tx_read(rt_core_t *c, uint8_t *buf, size_t max);
void rt_rx(rt_core_t *c, const uint8_t *buf, size_t n);
uint8_t rt_state(const rt_core_t *c);
uint8_t rt_reason(const rt_core_t *c);
uint16_t rt_output(const rt_core_t *c);
uint32_t rt_period_us(const rt_core_t *c);
uint32_t rt_samples(const rt_core_t *c);

#ifdef __cplusplus
}
#endif

#endif
