/* Control half of the core: the sample tick (relay, online PID, logger, host output) and
 * the limits that end a run in the safe state (rt_core.h). */
#include "rt_core.h"

#include "rt_internal.h"

void rt__control_start(rt_core_t *c)
{
    c->seq = 0;
    c->silent = 0;
    c->since_switch = 0;
    c->watch_dir = 0;
    c->sat_count = 0;
    c->frozen_count = 0;
    c->batch_n = 0;
    c->tx_dropped = 0;
    c->pid.i_term = 0.0f;
    c->pid.d_term = 0.0f;
    c->output = c->cfg.safe;
}

void rt__finish(rt_core_t *c, uint8_t reason, int32_t value)
{
    c->state = RT_STATE_DONE;
    c->reason = reason;
    c->output = c->cfg.safe;
    c->limit_value = value;
    rt__flush_batch(c);
    if (reason != RT_REASON_HOST_STOP && reason != RT_REASON_MAX_TIME) {
        rt__event(c, RT_EVENT_LIMIT, c->seq, reason, value);
    }
    rt__event(c, RT_EVENT_DONE, c->seq, reason, value);
}

void rt_overrun(rt_core_t *c)
{
    if (c->state == RT_STATE_RUNNING) {
        rt__finish(c, RT_REASON_OVERRUN, (int32_t)c->seq);
    }
}

/* A commanded change of the process input: y must now move in direction `dir`. */
static void arm_watch(rt_core_t *c, int8_t dir, uint16_t y)
{
    c->since_switch = 0;
    if (c->cfg.watch == 0) {
        return;
    }
    c->watch_dir = dir;
    c->watch_ok = 0;
    c->watch_start = c->seq;
    c->watch_ref = y;
    c->watch_worst = y;
}

/* Marlin's sense of a runaway: after a commanded change y must move the commanded way by
 * watch_delta (from the furthest it went the other way) within `watch` samples; once it has,
 * it must not turn back against the output by watch_delta before the next switch. Returns
 * the trip reason, or 0. */
static uint8_t check_watch(rt_core_t *c, uint16_t y)
{
    int32_t gain, against, delta = (int32_t)c->cfg.watch_delta;
    int8_t d = c->watch_dir;
    if (d == 0) {
        return 0;
    }
    if (c->watch_ok) {
        if (d > 0 ? y > c->watch_best : y < c->watch_best) {
            c->watch_best = y;
        }
        return d * ((int32_t)c->watch_best - (int32_t)y) >= delta ? RT_REASON_RUNAWAY : 0;
    }
    if (d > 0 ? y < c->watch_worst : y > c->watch_worst) {
        c->watch_worst = y;
    }
    gain = d * ((int32_t)y - (int32_t)c->watch_worst);
    if (gain >= delta) {
        c->watch_ok = 1; /* responded: from now on y must keep the commanded way */
        c->watch_best = y;
        return 0;
    }
    if (c->seq - c->watch_start < c->cfg.watch) {
        return 0;
    }
    against = d * ((int32_t)c->watch_ref - (int32_t)c->watch_worst);
    return against >= delta ? RT_REASON_RUNAWAY : RT_REASON_STUCK;
}

static int8_t direction(const rt_core_t *c, uint8_t high)
{
    int8_t d = high ? 1 : -1;
    return (c->cfg.flags & RT_FLAG_REVERSE) ? (int8_t)-d : d;
}

/* the relay on its error (1/256 count): decided at this sample, with hysteresis */
static void relay_decide(rt_core_t *c, uint16_t y, uint8_t first)
{
    int32_t yq = (int32_t)((uint32_t)y << 8);
    int32_t e = (c->cfg.flags & RT_FLAG_REVERSE) ? yq - c->cfg.setpoint_q8
                                                  : c->cfg.setpoint_q8 - yq;
    uint8_t high = c->relay_high;
    if (first) {
        high = e >= 0;
    } else if (high && e < -c->cfg.hysteresis_q8) {
        high = 0;
    } else if (!high && e > c->cfg.hysteresis_q8) {
        high = 1;
    }
    if (first || high != c->relay_high) {
        c->relay_high = high;
        arm_watch(c, direction(c, high), y);
        if (!first) {
            rt__event(c, RT_EVENT_SWITCH, c->seq, high, y);
        }
    }
}

/* Parallel PID on e = r - y, derivative on the measurement through a first-order filter
 * (backward Euler) and back-calculation anti-windup: the same discrete law as relaytune's
 * simulator, so an emulated online test matches a simulated one. */
static float pid_update(rt_core_t *c, float level, uint16_t y, uint8_t first)
{
    rt_pid_t *q = &c->pid;
    float yf = (float)y;
    float e = (float)c->cfg.setpoint_q8 * (1.0f / 256.0f) - yf;
    float v, vs;
    if (first) {
        q->y_prev = yf;
    }
    q->d_term = (q->tf * q->d_term - q->kd * (yf - q->y_prev)) / (q->tf + q->dt);
    v = level + q->kp * e + q->i_term + q->d_term;
    vs = v < (float)c->cfg.out_min ? (float)c->cfg.out_min
         : v > (float)c->cfg.out_max ? (float)c->cfg.out_max : v;
    q->i_term += q->kid * e;
    if (q->aw > 0.0f) {
        q->i_term += q->aw * (vs - v);
    }
    q->y_prev = yf;
    return vs;
}

static uint16_t clamp_out(const rt_core_t *c, uint16_t v)
{
    return v < c->cfg.out_min ? c->cfg.out_min : v > c->cfg.out_max ? c->cfg.out_max : v;
}

/* an external or host-commanded input crossing u_mid counts as a switch */
static void edge(rt_core_t *c, uint16_t v, uint16_t y, uint8_t first)
{
    uint8_t high = v > c->cfg.u_mid;
    if (first || high != c->edge_high) {
        c->edge_high = high;
        arm_watch(c, direction(c, high), y);
        if (!first) {
            rt__event(c, RT_EVENT_SWITCH, c->seq, high, y);
        }
    }
}

static uint8_t check_limits(rt_core_t *c, uint16_t y)
{
    const rt_config_t *k = &c->cfg;
    if (y > k->pv_max) {
        return RT_REASON_PV_HIGH;
    }
    if (y < k->pv_min) {
        return RT_REASON_PV_LOW;
    }
    if (k->saturation != 0) {
        c->sat_count = (y == 0 || y >= c->board->y_max) ? (uint16_t)(c->sat_count + 1u) : 0;
        if (c->sat_count >= k->saturation) {
            return RT_REASON_SATURATED;
        }
    }
    if (k->frozen != 0) {
        /* a live sensor's last bit moves; a hung digital one repeats its last reading */
        c->frozen_count = (c->seq > 0 && y == c->prev_y) ? (uint16_t)(c->frozen_count + 1u) : 0;
        c->prev_y = y;
        if (c->frozen_count >= k->frozen) {
            return RT_REASON_FROZEN;
        }
    }
    if (k->cycle_timeout != 0 && c->since_switch >= k->cycle_timeout) {
        return RT_REASON_NO_SWITCH;
    }
    return check_watch(c, y);
}

static void record(rt_core_t *c, uint16_t u, uint16_t y)
{
    uint16_t *h = c->history[c->seq & (RT_HISTORY - 1u)];
    h[0] = u;
    h[1] = y;
    if (c->batch_n == 0) {
        c->batch_seq = c->seq;
    }
    c->batch[c->batch_n][0] = u;
    c->batch[c->batch_n][1] = y;
    c->batch_n++;
    if (c->batch_n >= c->cfg.samples_per_frame) {
        rt__flush_batch(c);
    }
}

uint16_t rt_tick(rt_core_t *c, uint16_t y, uint16_t u)
{
    const rt_config_t *k = &c->cfg;
    uint16_t out = k->safe, rec_u;
    uint8_t trip, first;
    c->last_y = y;
    c->last_u = u;
    if (c->state != RT_STATE_RUNNING) {
        c->output = k->safe;
        return c->output;
    }
    if (k->host_timeout != 0 && ++c->silent >= k->host_timeout) {
        rt__finish(c, RT_REASON_HOST_LOST, (int32_t)c->silent);
        return c->output;
    }
    first = c->seq == k->rest;
    if (c->seq >= k->rest) {
        c->since_switch++;
        if (first) {
            if (k->flags & RT_FLAG_SETPOINT_FROM_FIRST) {
                c->cfg.setpoint_q8 = (int32_t)((uint32_t)y << 8);
            }
        }
        switch (k->mode) {
        case RT_MODE_RELAY:
            relay_decide(c, y, first);
            out = c->relay_high ? k->out_high : k->out_low;
            break;
        case RT_MODE_ONLINE:
            relay_decide(c, y, first);
            out = (uint16_t)(pid_update(c, (float)(c->relay_high ? k->out_high : k->out_low),
                                        y, first) + 0.5f);
            break;
        case RT_MODE_LOGGER:
            edge(c, u, y, first);
            break;
        default: /* RT_MODE_HOST */
            out = clamp_out(c, c->host_output);
            edge(c, out, y, first);
            break;
        }
        if (first) {
            rt__event(c, RT_EVENT_STARTED, c->seq, c->cfg.setpoint_q8,
                      k->mode == RT_MODE_LOGGER || k->mode == RT_MODE_HOST ? c->edge_high
                                                                           : c->relay_high);
        }
    }
    trip = check_limits(c, y);
    if (trip) {
        out = k->safe;
    }
    c->output = out;
    rec_u = k->mode == RT_MODE_LOGGER ? u : out;
    record(c, rec_u, y);
    c->seq++;
    if (trip) {
        /* the value that tripped: y, or how long no switch came */
        rt__finish(c, trip, trip == RT_REASON_NO_SWITCH ? (int32_t)c->since_switch : (int32_t)y);
    } else if (k->max_samples != 0 && c->seq >= k->max_samples) {
        rt__finish(c, RT_REASON_MAX_TIME, (int32_t)c->seq);
    }
    return c->output;
}
