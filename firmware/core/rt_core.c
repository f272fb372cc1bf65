/* Protocol half of the core: commands in, replies, events and samples out (rt_core.h). */
#include "rt_core.h"

#include "rt_internal.h"

size_t rt_core_size(void)
{
    return sizeof(rt_core_t);
}

void rt_init(rt_core_t *c, const rt_board_t *board)
{
    memset(c, 0, sizeof *c);
    c->board = board;
    c->state = RT_STATE_IDLE;
    c->output = board->safe_default;
    c->cfg.safe = board->safe_default;
    c->cfg.samples_per_frame = 1;
    c->last_cmd = 0xFF; /* no command seen yet */
    rt_decoder_init(&c->dec);
}

static size_t tx_free(const rt_core_t *c)
{
    return (size_t)(RT_TX_SIZE - 1u - (uint8_t)(c->tx_head - c->tx_tail));
}

int rt__send(rt_core_t *c, const uint8_t *payload, size_t n, size_t reserve)
{
    uint8_t frame[RT_MAX_FRAME];
    size_t len = rt_frame_encode(payload, n, frame), i;
    uint8_t h;
    if (len == 0 || tx_free(c) < len + reserve) {
        return 0;
    }
    h = c->tx_head;
    for (i = 0; i < len; i++) {
        c->tx[h] = frame[i];
        h = (uint8_t)(h + 1u);
    }
    c->tx_head = h; /* publish the whole frame at once to the interrupt */
    return 1;
}

size_t rt_tx_read(rt_core_t *c, uint8_t *buf, size_t max)
{
    size_t n = 0;
    while (n < max && rt_tx_pop(c, &buf[n])) {
        n++;
    }
    return n;
}

void rt__event(rt_core_t *c, uint8_t kind, uint32_t seq, int32_t a, int32_t b)
{
    uint8_t p[RT_EVENT_LEN];
    p[0] = RT_MSG_EVENT;
    p[1] = kind;
    rt_put32(p + 2, seq);
    rt_put32(p + 6, (uint32_t)a);
    rt_put32(p + 10, (uint32_t)b);
    (void)rt__send(c, p, sizeof p, 0);
}

static int send_samples(rt_core_t *c, uint32_t first, uint8_t n, uint16_t (*s)[2], size_t reserve)
{
    uint8_t p[6 + 4 * RT_MAX_BATCH];
    uint8_t i;
    p[0] = RT_MSG_SAMPLES;
    rt_put32(p + 1, first);
    p[5] = n;
    for (i = 0; i < n; i++) {
        rt_put16(p + 6 + 4 * i, s[i][0]);
        rt_put16(p + 8 + 4 * i, s[i][1]);
    }
    return rt__send(c, p, 6u + 4u * n, reserve);
}

void rt__flush_batch(rt_core_t *c)
{
    if (c->batch_n == 0) {
        return;
    }
    /* a batch that does not fit stays in the history for RESEND */
    if (!send_samples(c, c->batch_seq, c->batch_n, c->batch, RT_REPLY_RESERVE)) {
        c->tx_dropped = (uint16_t)(c->tx_dropped + c->batch_n);
    }
    c->batch_n = 0;
}

static void reply(rt_core_t *c, uint8_t tag, uint8_t cmd, uint8_t err, uint8_t field)
{
    uint8_t p[5];
    c->last_tag = tag;
    c->last_cmd = cmd;
    c->last_err = err;
    c->last_field = field;
    p[0] = err ? RT_MSG_NAK : RT_MSG_ACK;
    p[1] = tag;
    p[2] = cmd;
    p[3] = err;
    p[4] = field;
    (void)rt__send(c, p, err ? 5u : 3u, 0);
}

static void hello(rt_core_t *c, uint8_t tag)
{
    const rt_board_t *b = c->board;
    uint8_t p[RT_HELLO_ACK_LEN];
    p[0] = RT_MSG_HELLO_ACK;
    p[1] = tag;
    p[2] = RT_PROTOCOL_VERSION;
    p[3] = RT_FIRMWARE_MAJOR;
    p[4] = RT_FIRMWARE_MINOR;
    p[5] = RT_FIRMWARE_PATCH;
    memcpy(p + 6, b->name, RT_BOARD_NAME_LEN);
    rt_put16(p + 18, b->y_max);
    rt_put16(p + 20, b->u_adc_max);
    rt_put16(p + 22, b->out_max);
    rt_put16(p + 24, b->safe_default);
    rt_put32(p + 26, b->min_period_us);
    rt_put32(p + 30, b->max_period_us);
    rt_put16(p + 34, (uint16_t)RT_HISTORY);
    p[36] = b->features;
    rt_putf(p + 37, b->y_scale);
    rt_putf(p + 41, b->y_offset);
    rt_putf(p + 45, b->out_scale);
    rt_putf(p + 49, b->out_offset);
    rt_putf(p + 53, b->ua_scale);
    rt_putf(p + 57, b->ua_offset);
    (void)rt__send(c, p, sizeof p, 0);
}

static void status(rt_core_t *c, uint8_t tag)
{
    uint8_t p[RT_STATUS_LEN];
    p[0] = RT_MSG_STATUSREPLY;
    p[1] = tag;
    p[2] = c->state;
    p[3] = c->reason;
    rt_put32(p + 4, c->seq);
    rt_put16(p + 8, c->output);
    rt_put16(p + 10, c->last_y);
    rt_put16(p + 12, c->last_u);
    rt_put32(p + 14, (uint32_t)c->cfg.setpoint_q8);
    rt_put16(p + 18, c->rx_errors);
    rt_put16(p + 20, c->tx_dropped);
    p[22] = c->cfg.mode;
    (void)rt__send(c, p, sizeof p, 0);
}

/* Validate and adopt a configuration; returns 0 or an error code, with *field the offset
 * of the offending field. */
static uint8_t configure(rt_core_t *c, const uint8_t *p, size_t n, uint8_t *field)
{
    const rt_board_t *b = c->board;
    rt_config_t k;
    uint8_t need_levels;
    *field = 0;
    if (n != RT_CFG_LEN) {
        return RT_ERR_LENGTH;
    }
    if (c->state == RT_STATE_RUNNING) {
        return RT_ERR_BUSY;
    }
    k.mode = p[RT_CFG_MODE];
    k.flags = p[RT_CFG_FLAGS];
    k.period_us = rt_get32(p + RT_CFG_PERIOD);
    k.setpoint_q8 = (int32_t)rt_get32(p + RT_CFG_SETPOINT);
    k.hysteresis_q8 = (int32_t)rt_get32(p + RT_CFG_HYSTERESIS);
    k.out_high = rt_get16(p + RT_CFG_OUT_HIGH);
    k.out_low = rt_get16(p + RT_CFG_OUT_LOW);
    k.out_min = rt_get16(p + RT_CFG_OUT_MIN);
    k.out_max = rt_get16(p + RT_CFG_OUT_MAX);
    k.safe = rt_get16(p + RT_CFG_SAFE);
    k.pv_min = rt_get16(p + RT_CFG_PV_MIN);
    k.pv_max = rt_get16(p + RT_CFG_PV_MAX);
    k.max_samples = rt_get32(p + RT_CFG_MAX_SAMPLES);
    k.rest = rt_get32(p + RT_CFG_REST);
    k.host_timeout = rt_get32(p + RT_CFG_HOST_TIMEOUT);
    k.watch = rt_get32(p + RT_CFG_WATCH);
    k.watch_delta = rt_get16(p + RT_CFG_WATCH_DELTA);
    k.cycle_timeout = rt_get32(p + RT_CFG_CYCLE_TIMEOUT);
    k.saturation = rt_get16(p + RT_CFG_SATURATION);
    k.u_mid = rt_get16(p + RT_CFG_U_MID);
    k.samples_per_frame = p[RT_CFG_SAMPLES_PER_FRAME];
    k.frozen = rt_get16(p + RT_CFG_FROZEN);

    *field = RT_CFG_MODE;
    if (k.mode > RT_MODE_HOST ||
        (k.mode == RT_MODE_ONLINE && !(b->features & RT_FEAT_PID)) ||
        (k.mode == RT_MODE_LOGGER && !(b->features & RT_FEAT_LOGGER)) ||
        (k.mode == RT_MODE_HOST && !(b->features & RT_FEAT_HOST))) {
        return RT_ERR_MODE;
    }
    *field = RT_CFG_FLAGS;
    if (k.flags & ~(RT_FLAG_SETPOINT_FROM_FIRST | RT_FLAG_REVERSE)) {
        return RT_ERR_VALUE;
    }
    *field = RT_CFG_PERIOD;
    if (k.period_us < b->min_period_us || k.period_us > b->max_period_us) {
        return RT_ERR_PERIOD;
    }
    *field = RT_CFG_HYSTERESIS;
    if (k.hysteresis_q8 < 0) {
        return RT_ERR_VALUE;
    }
    *field = RT_CFG_OUT_MAX;
    if (k.out_min > k.out_max || k.out_max > b->out_max) {
        return RT_ERR_LIMITS;
    }
    need_levels = k.mode == RT_MODE_RELAY || k.mode == RT_MODE_ONLINE;
    *field = RT_CFG_OUT_HIGH;
    if (need_levels && (k.out_high < k.out_min || k.out_high > k.out_max)) {
        return RT_ERR_LEVELS;
    }
    *field = RT_CFG_OUT_LOW;
    if (need_levels && (k.out_low < k.out_min || k.out_low > k.out_max)) {
        return RT_ERR_LEVELS;
    }
    *field = RT_CFG_SAFE;
    if (k.safe > b->out_max) {
        return RT_ERR_LIMITS;
    }
    *field = RT_CFG_PV_MAX;
    if (k.pv_min > k.pv_max) {
        return RT_ERR_LIMITS;
    }
    *field = RT_CFG_SAMPLES_PER_FRAME;
    if (k.samples_per_frame < 1 || k.samples_per_frame > RT_MAX_BATCH) {
        return RT_ERR_VALUE;
    }
    *field = RT_CFG_PERIOD;
    if (b->set_period != 0 && !b->set_period(k.period_us, b->ctx)) {
        return RT_ERR_PERIOD;
    }
    *field = 0;
    c->cfg = k;
    c->configured = 1;
    c->pid.set = 0; /* gains are per configuration: a new period changes their constants */
    c->state = RT_STATE_READY;
    c->reason = RT_REASON_NONE;
    c->output = k.safe;
    return 0;
}

static uint8_t set_pid(rt_core_t *c, const uint8_t *p, size_t n, uint8_t *field)
{
    rt_pid_t *q = &c->pid;
    float v[5];
    uint8_t i;
    *field = 0;
    if (n != RT_PID_LEN) {
        return RT_ERR_LENGTH;
    }
    if (c->state == RT_STATE_RUNNING) {
        return RT_ERR_BUSY;
    }
    if (!c->configured) {
        return RT_ERR_NOT_CONFIGURED;
    }
    for (i = 0; i < 5; i++) {
        v[i] = rt_getf(p + 2 + 4 * i);
        *field = (uint8_t)(2 + 4 * i);
        /* finite (NaN fails the comparison), and tf, tt never negative */
        if (!(v[i] > -3.0e38f && v[i] < 3.0e38f) || (i >= 3 && v[i] < 0.0f)) {
            return RT_ERR_VALUE;
        }
    }
    q->kp = v[0];
    q->ki = v[1];
    q->kd = v[2];
    q->tf = v[3];
    q->tt = v[4];
    q->dt = (float)c->cfg.period_us * 1.0e-6f;
    q->kid = q->ki * q->dt;
    q->aw = q->tt > 0.0f ? q->dt / q->tt : 0.0f;
    q->set = 1;
    *field = 0;
    return 0;
}

static uint8_t start(rt_core_t *c, uint8_t *field)
{
    *field = 0;
    if (c->state == RT_STATE_RUNNING) {
        return RT_ERR_BUSY;
    }
    if (!c->configured) {
        return RT_ERR_NOT_CONFIGURED;
    }
    if (c->cfg.mode == RT_MODE_ONLINE && !c->pid.set) {
        *field = RT_MSG_PID;
        return RT_ERR_NOT_CONFIGURED;
    }
    rt__control_start(c);
    c->state = RT_STATE_RUNNING;
    c->reason = RT_REASON_NONE;
    return 0;
}

/* Samples again from the history, in frames. Samples of the batch being filled are not sent
 * yet and come by themselves; only a range wholly older than the history is gone. */
static uint8_t resend(rt_core_t *c, const uint8_t *p, size_t n)
{
    uint32_t first, last, oldest, end, s;
    uint16_t buf[RT_MAX_BATCH][2];
    uint8_t k, per = c->cfg.samples_per_frame;
    if (n != 8) {
        return RT_ERR_LENGTH;
    }
    first = rt_get32(p + 2);
    last = first + rt_get16(p + 6); /* one past the last sample asked for */
    end = c->batch_n ? c->batch_seq : c->seq;
    oldest = c->seq > RT_HISTORY ? c->seq - RT_HISTORY : 0;
    if (last <= oldest && last > first) {
        return RT_ERR_GONE;
    }
    if (first < oldest) {
        first = oldest;
    }
    if (last > end) {
        last = end;
    }
    for (s = first; s < last; s += k) {
        for (k = 0; k < per && s + k < last; k++) {
            buf[k][0] = c->history[(s + k) & (RT_HISTORY - 1u)][0];
            buf[k][1] = c->history[(s + k) & (RT_HISTORY - 1u)][1];
        }
        if (!send_samples(c, s, k, buf, RT_REPLY_RESERVE)) {
            break; /* the host asks again for what is still missing */
        }
    }
    return 0;
}

static void command(rt_core_t *c, const uint8_t *p, size_t n)
{
    uint8_t type = p[0], tag, err = 0, field = 0;
    c->silent = 0; /* any valid frame proves the host is alive */
    if (n < 2) {
        c->rx_errors++;
        return;
    }
    tag = p[1];
    if (type == RT_MSG_STATUS) {
        status(c, tag);
        return;
    }
    if (type == RT_MSG_HELLO) {
        hello(c, tag);
        return;
    }
    /* a repeated command (its reply was lost) is answered again, not executed twice */
    if (tag == c->last_tag && type == c->last_cmd && type != RT_MSG_RESEND &&
        type != RT_MSG_SET_OUTPUT) {
        reply(c, tag, type, c->last_err, c->last_field);
        return;
    }
    switch (type) {
    case RT_MSG_CONFIGURE:
        err = configure(c, p, n, &field);
        break;
    case RT_MSG_PID:
        err = set_pid(c, p, n, &field);
        break;
    case RT_MSG_START:
        err = n == 2 ? start(c, &field) : RT_ERR_LENGTH;
        break;
    case RT_MSG_STOP:
        if (n != 2) {
            err = RT_ERR_LENGTH;
        } else if (c->state == RT_STATE_RUNNING) {
            rt__finish(c, RT_REASON_HOST_STOP, 0);
        }
        break;
    case RT_MSG_SET_OUTPUT:
        if (n != 4) {
            err = RT_ERR_LENGTH;
        } else if (c->cfg.mode != RT_MODE_HOST || !c->configured) {
            err = RT_ERR_STATE;
        } else {
            c->host_output = rt_get16(p + 2);
        }
        break;
    case RT_MSG_RESEND:
        err = resend(c, p, n);
        break;
    default:
        err = RT_ERR_UNKNOWN;
        break;
    }
    reply(c, tag, type, err, field);
}

void rt_rx_byte(rt_core_t *c, uint8_t byte)
{
    size_t n;
    int r = rt_decoder_push(&c->dec, byte, &n);
    if (r == RT_DECODE_FRAME) {
        command(c, c->dec.buf, n);
    } else if (r == RT_DECODE_ERROR) {
        c->rx_errors++;
    }
}

void rt_rx(rt_core_t *c, const uint8_t *buf, size_t n)
{
    size_t i;
    for (i = 0; i < n; i++) {
        rt_rx_byte(c, buf[i]);
    }
}

uint8_t rt_state(const rt_core_t *c) { return c->state; }
uint8_t rt_reason(const rt_core_t *c) { return c->reason; }
uint16_t rt_output(const rt_core_t *c) { return c->output; }
uint32_t rt_period_us(const rt_core_t *c) { return c->cfg.period_us; }
uint32_t rt_samples(const rt_core_t *c) { return c->seq; }
