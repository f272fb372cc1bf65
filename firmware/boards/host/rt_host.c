/* Host board: the firmware core as a shared library for the emulator (relaytune.hardware).
 *
 * The emulator owns the memory (rth_size() bytes) and the clock: it calls rth_tick() once per
 * emulated sample with the ADC codes it computed from its plant, passes received bytes to
 * rth_rx() and drains rth_tx() at the emulated baud rate. Nothing here keeps global state, so
 * one process can run several emulated boards.
 */
#include <string.h>

#include "rt_core.h"

typedef struct {
    rt_board_t board;
    rt_core_t core;
} rt_host_t;

size_t rth_size(void)
{
    return sizeof(rt_host_t);
}

uint32_t rth_protocol_version(void)
{
    return RT_PROTOCOL_VERSION;
}

uint32_t rth_history(void)
{
    return RT_HISTORY;
}

/* cal: y_scale, y_offset, out_scale, out_offset, ua_scale, ua_offset */
void rth_init(void *mem, const char *name, uint16_t y_max, uint16_t u_adc_max, uint16_t out_max,
              uint16_t safe_default, uint32_t min_period_us, uint32_t max_period_us,
              uint8_t features, const float *cal)
{
    rt_host_t *h = (rt_host_t *)mem;
    size_t i;
    memset(h, 0, sizeof *h);
    for (i = 0; i < RT_BOARD_NAME_LEN && name[i] != '\0'; i++) {
        h->board.name[i] = name[i]; /* NUL-padded by the memset, unterminated at 12 */
    }
    h->board.y_max = y_max;
    h->board.u_adc_max = u_adc_max;
    h->board.out_max = out_max;
    h->board.safe_default = safe_default;
    h->board.min_period_us = min_period_us;
    h->board.max_period_us = max_period_us;
    h->board.features = features;
    h->board.y_scale = cal[0];
    h->board.y_offset = cal[1];
    h->board.out_scale = cal[2];
    h->board.out_offset = cal[3];
    h->board.ua_scale = cal[4];
    h->board.ua_offset = cal[5];
    h->board.set_period = 0; /* the emulator's clock takes any period in range */
    rt_init(&h->core, &h->board);
}

uint16_t rth_tick(void *mem, uint16_t y, uint16_t u)
{
    return rt_tick(&((rt_host_t *)mem)->core, y, u);
}

void rth_overrun(void *mem)
{
    rt_overrun(&((rt_host_t *)mem)->core);
}

void rth_rx(void *mem, const uint8_t *buf, size_t n)
{
    rt_rx(&((rt_host_t *)mem)->core, buf, n);
}

size_t rth_tx(void *mem, uint8_t *buf, size_t max)
{
    return rt_tx_read(&((rt_host_t *)mem)->core, buf, max);
}

size_t rth_tx_pending(void *mem)
{
    const rt_core_t *c = &((rt_host_t *)mem)->core;
    return (uint8_t)(c->tx_head - c->tx_tail);
}

uint8_t rth_state(void *mem) { return rt_state(&((rt_host_t *)mem)->core); }
uint8_t rth_reason(void *mem) { return rt_reason(&((rt_host_t *)mem)->core); }
uint16_t rth_output(void *mem) { return rt_output(&((rt_host_t *)mem)->core); }
uint32_t rth_period_us(void *mem) { return rt_period_us(&((rt_host_t *)mem)->core); }
uint32_t rth_samples(void *mem) { return rt_samples(&((rt_host_t *)mem)->core); }
