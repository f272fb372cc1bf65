/* Functions shared by the two halves of the core (protocol in rt_core.c, control in
 * rt_control.c); not part of the board interface. */
#ifndef RT_INTERNAL_H
#define RT_INTERNAL_H

#include "rt_core.h"

/* Queue one frame; returns 0 (and queues nothing) when it does not fit, keeping `reserve`
 * bytes free for replies. */
int rt__send(rt_core_t *c, const uint8_t *payload, size_t n, size_t reserve);
void rt__event(rt_core_t *c, uint8_t kind, uint32_t seq, int32_t a, int32_t b);
/* Send the samples of the current batch (if any). */
void rt__flush_batch(rt_core_t *c);
/* End the run: output to the safe value, flush, report the reason. */
void rt__finish(rt_core_t *c, uint8_t reason, int32_t value);
/* Reset the per-run state at START. */
void rt__control_start(rt_core_t *c);

/* bytes kept free in the transmit queue for replies when samples are queued */
#define RT_REPLY_RESERVE 48u

#endif
