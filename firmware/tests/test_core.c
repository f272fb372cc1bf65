/* The core: the shared message vectors, relay and PID decisions, every limit, the protocol's
 * duplicate and resend rules. Expected values are worked out by hand in the comments. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "rt_core.h"
#include "rt_test.h"

static rt_board_t test_board(void)
{
    rt_board_t b;
    memset(&b, 0, sizeof b);
    strcpy(b.name, "vectors");
    b.y_max = 1023;
    b.u_adc_max = 1023;
    b.out_max = 255;
    b.safe_default = 0;
    b.min_period_us = 500;
    b.max_period_us = 4194304UL;
    b.features = RT_FEAT_PID | RT_FEAT_LOGGER | RT_FEAT_HOST | RT_FEAT_RESEND;
    b.y_scale = 5.0f / 1024.0f;
    b.out_scale = 5.0f / 255.0f;
    b.ua_scale = 5.0f / 1024.0f;
    return b;
}

/* ---- helpers: frames in, frames out ------------------------------------------------ */
typedef struct {
    int n;
    uint8_t len[64];
    uint8_t p[64][RT_MAX_PAYLOAD];
} frames_t;

static void send(rt_core_t *c, const uint8_t *payload, size_t n)
{
    uint8_t f[RT_MAX_FRAME];
    size_t m = rt_frame_encode(payload, n, f);
    rt_rx(c, f, m);
}

static void drain(rt_core_t *c, frames_t *out)
{
    rt_decoder_t d;
    uint8_t b;
    size_t n;
    rt_decoder_init(&d);
    out->n = 0;
    while (rt_tx_pop(c, &b)) {
        if (rt_decoder_push(&d, b, &n) == RT_DECODE_FRAME && out->n < 64) {
            memcpy(out->p[out->n], d.buf, n);
            out->len[out->n++] = (uint8_t)n;
        }
    }
}

static int count_type(const frames_t *f, uint8_t type)
{
    int i, k = 0;
    for (i = 0; i < f->n; i++) {
        k += f->p[i][0] == type;
    }
    return k;
}

/* the EVENT of `kind` in `f`, or NULL */
static const uint8_t *find_event(const frames_t *f, uint8_t kind)
{
    int i;
    for (i = 0; i < f->n; i++) {
        if (f->p[i][0] == RT_MSG_EVENT && f->p[i][1] == kind) {
            return f->p[i];
        }
    }
    return NULL;
}

typedef struct {
    uint8_t mode, flags, spf;
    uint32_t period, rest, max_samples, host_timeout, watch, cycle_timeout;
    int32_t setpoint_q8, hyst_q8;
    uint16_t high, low, omin, omax, safe, pvmin, pvmax, watch_delta, saturation, u_mid, frozen;
} cfg_t;

static cfg_t default_cfg(void)
{
    cfg_t k;
    memset(&k, 0, sizeof k);
    k.mode = RT_MODE_RELAY;
    k.spf = 1;
    k.period = 1000;
    k.setpoint_q8 = 500 * 256;
    k.high = 200;
    k.low = 20;
    k.omax = 255;
    k.pvmax = 1023;
    return k;
}

static size_t cfg_payload(const cfg_t *k, uint8_t tag, uint8_t *p)
{
    memset(p, 0, RT_CFG_LEN);
    p[0] = RT_MSG_CONFIGURE;
    p[1] = tag;
    p[RT_CFG_MODE] = k->mode;
    p[RT_CFG_FLAGS] = k->flags;
    rt_put32(p + RT_CFG_PERIOD, k->period);
    rt_put32(p + RT_CFG_SETPOINT, (uint32_t)k->setpoint_q8);
    rt_put32(p + RT_CFG_HYSTERESIS, (uint32_t)k->hyst_q8);
    rt_put16(p + RT_CFG_OUT_HIGH, k->high);
    rt_put16(p + RT_CFG_OUT_LOW, k->low);
    rt_put16(p + RT_CFG_OUT_MIN, k->omin);
    rt_put16(p + RT_CFG_OUT_MAX, k->omax);
    rt_put16(p + RT_CFG_SAFE, k->safe);
    rt_put16(p + RT_CFG_PV_MIN, k->pvmin);
    rt_put16(p + RT_CFG_PV_MAX, k->pvmax);
    rt_put32(p + RT_CFG_MAX_SAMPLES, k->max_samples);
    rt_put32(p + RT_CFG_REST, k->rest);
    rt_put32(p + RT_CFG_HOST_TIMEOUT, k->host_timeout);
    rt_put32(p + RT_CFG_WATCH, k->watch);
    rt_put16(p + RT_CFG_WATCH_DELTA, k->watch_delta);
    rt_put32(p + RT_CFG_CYCLE_TIMEOUT, k->cycle_timeout);
    rt_put16(p + RT_CFG_SATURATION, k->saturation);
    rt_put16(p + RT_CFG_U_MID, k->u_mid);
    p[RT_CFG_SAMPLES_PER_FRAME] = k->spf;
    rt_put16(p + RT_CFG_FROZEN, k->frozen);
    return RT_CFG_LEN;
}

/* configure + start; returns the error of the first NAK, 0 when both were acknowledged */
static int begin(rt_core_t *c, const cfg_t *k, uint8_t *tag)
{
    uint8_t p[RT_CFG_LEN], s[2];
    frames_t f;
    send(c, p, cfg_payload(k, (*tag)++, p));
    drain(c, &f);
    if (f.n != 1 || f.p[0][0] != RT_MSG_ACK) {
        return f.n == 1 && f.p[0][0] == RT_MSG_NAK ? f.p[0][3] : -1;
    }
    s[0] = RT_MSG_START;
    s[1] = (*tag)++;
    send(c, s, 2);
    drain(c, &f);
    return f.n == 1 && f.p[0][0] == RT_MSG_ACK ? 0 : -1;
}

static void simple(rt_core_t *c, uint8_t type, uint8_t tag)
{
    uint8_t s[2];
    s[0] = type;
    s[1] = tag;
    send(c, s, 2);
}

/* ---- the shared vectors ----------------------------------------------------------- */
static void run_vector(const rt_vec_line_t *l, const rt_board_t *b)
{
    /* "exchange IN_FRAMES OUT_FRAMES": feed IN, compare every byte sent back */
    static rt_core_t c;
    uint8_t in[2048], out[2048], got[2048];
    int nin = rt_hex(l->field[1], in, sizeof in), nout = rt_hex(l->field[2], out, sizeof out);
    size_t m;
    rt_init(&c, b);
    CHECK(nin > 0 && nout >= 0);
    rt_rx(&c, in, (size_t)nin);
    m = rt_tx_read(&c, got, sizeof got);
    CHECK_EQ(m, nout);
    CHECK(m == (size_t)nout && memcmp(got, out, m) == 0);
    if (m != (size_t)nout || memcmp(got, out, m) != 0) {
        fprintf(stderr, "  vector: %s\n", l->field[1]);
    }
}

/* comma-separated integers -> values; returns the count */
static int parse_list(const char *text, long *out, int max)
{
    char buf[RT_VEC_FIELD_LEN];
    char *tok;
    int n = 0;
    strcpy(buf, text);
    for (tok = strtok(buf, ","); tok && n < max; tok = strtok(NULL, ",")) {
        out[n++] = strtol(tok, NULL, 10);
    }
    return n;
}

static void run_tick_vector(const rt_vec_line_t *l, const rt_board_t *b)
{
    /* "ticks IN Y1,Y2,.. OUT1,OUT2,.. POST TX": feed IN, tick with each y (u = 0) and expect
     * each output, feed POST ('-' for none), then compare every byte sent since the start */
    static rt_core_t c;
    static uint8_t in[2048], post[2048], want[4096], got[4096];
    long ys[64], outs[64];
    int nin = rt_hex(l->field[1], in, sizeof in);
    int ny = parse_list(l->field[2], ys, 64), no = parse_list(l->field[3], outs, 64);
    int npost = strcmp(l->field[4], "-") == 0 ? 0 : rt_hex(l->field[4], post, sizeof post);
    int nw = rt_hex(l->field[5], want, sizeof want), i;
    size_t m = 0;
    rt_init(&c, b);
    CHECK(nin > 0 && nw > 0 && npost >= 0);
    CHECK_EQ(ny, no);
    rt_rx(&c, in, (size_t)nin);
    m += rt_tx_read(&c, got + m, sizeof got - m);
    for (i = 0; i < ny && i < no; i++) {
        CHECK_EQ(rt_tick(&c, (uint16_t)ys[i], 0), outs[i]);
        m += rt_tx_read(&c, got + m, sizeof got - m);
    }
    rt_rx(&c, post, (size_t)npost);
    m += rt_tx_read(&c, got + m, sizeof got - m);
    CHECK_EQ(m, nw);
    CHECK(m == (size_t)nw && memcmp(got, want, m) == 0);
}

static void check_vectors(const rt_vectors_t *v)
{
    rt_board_t b = test_board();
    int i, exchanges = 0, ticks = 0;
    for (i = 0; i < v->n; i++) {
        const rt_vec_line_t *l = &v->line[i];
        if (l->n == 3 && strcmp(l->field[0], "exchange") == 0) {
            run_vector(l, &b);
            exchanges++;
        } else if (l->n == 6 && strcmp(l->field[0], "ticks") == 0) {
            run_tick_vector(l, &b);
            ticks++;
        }
    }
    CHECK(exchanges >= 5);
    CHECK(ticks >= 2);
}

/* ---- behaviour -------------------------------------------------------------------- */
static rt_core_t core; /* large: static, and re-initialised by each test */

static void relay_hysteresis(void)
{
    /* setpoint 500, hysteresis 10.5 counts: on while y < 500 - 10.5 ... off above 510.5 */
    rt_board_t b = test_board();
    cfg_t k = default_cfg();
    uint8_t tag = 1;
    const uint16_t ys[] = {480, 505, 510, 511, 495, 490, 489, 500};
    const uint16_t want[] = {200, 200, 200, 20, 20, 20, 200, 200};
    frames_t f;
    size_t i;
    k.hyst_q8 = (int32_t)(10.5 * 256);
    rt_init(&core, &b);
    CHECK_EQ(begin(&core, &k, &tag), 0);
    for (i = 0; i < sizeof ys / sizeof ys[0]; i++) {
        CHECK_EQ(rt_tick(&core, ys[i], 0), want[i]);
    }
    drain(&core, &f);
    CHECK_EQ(count_type(&f, RT_MSG_SAMPLES), 8);
    CHECK(find_event(&f, RT_EVENT_STARTED) != NULL);
    CHECK_EQ(rt_samples(&core), 8);
    /* two switches: to low at sample 3 (y 511), to high at sample 6 (y 489) */
    {
        int i2, sw = 0;
        for (i2 = 0; i2 < f.n; i2++) {
            if (f.p[i2][0] == RT_MSG_EVENT && f.p[i2][1] == RT_EVENT_SWITCH) {
                CHECK_EQ(rt_get32(f.p[i2] + 2), sw == 0 ? 3 : 6);
                CHECK_EQ(rt_get32(f.p[i2] + 6), sw == 0 ? 0 : 1);
                sw++;
            }
        }
        CHECK_EQ(sw, 2);
    }
    /* starting above the setpoint starts low; reverse action inverts it */
    rt_init(&core, &b);
    CHECK_EQ(begin(&core, &k, &tag), 0);
    CHECK_EQ(rt_tick(&core, 600, 0), 20);
    k.flags = RT_FLAG_REVERSE;
    rt_init(&core, &b);
    CHECK_EQ(begin(&core, &k, &tag), 0);
    CHECK_EQ(rt_tick(&core, 600, 0), 200);
    CHECK_EQ(rt_tick(&core, 480, 0), 20);
}

static void rest_and_setpoint_from_first(void)
{
    rt_board_t b = test_board();
    cfg_t k = default_cfg();
    uint8_t tag = 1;
    frames_t f;
    const uint8_t *ev;
    k.rest = 3;
    k.safe = 7;
    k.flags = RT_FLAG_SETPOINT_FROM_FIRST;
    rt_init(&core, &b);
    CHECK_EQ(begin(&core, &k, &tag), 0);
    CHECK_EQ(rt_tick(&core, 300, 0), 7); /* rest: the safe output */
    CHECK_EQ(rt_tick(&core, 301, 0), 7);
    CHECK_EQ(rt_tick(&core, 302, 0), 7);
    CHECK_EQ(rt_tick(&core, 310, 0), 200); /* setpoint := 310, e = 0 >= 0: on */
    CHECK_EQ(rt_tick(&core, 311, 0), 20);  /* e = -1 < 0 (no hysteresis): off */
    drain(&core, &f);
    ev = find_event(&f, RT_EVENT_STARTED);
    CHECK(ev != NULL);
    if (ev) {
        CHECK_EQ(rt_get32(ev + 2), 3);
        CHECK_EQ((int32_t)rt_get32(ev + 6), 310 * 256);
    }
}

/* the PID law in double precision, written out independently */
static void pid_law(void)
{
    rt_board_t b = test_board();
    cfg_t k = default_cfg();
    uint8_t tag = 1, p[RT_CFG_LEN];
    frames_t f;
    const double kp = 0.8, ki = 2.5, kd = 0.01, tf = 0.004, tt = 0.05, dt = 0.001;
    double it = 0.0, d = 0.0, yprev = 0.0;
    int i;
    k.mode = RT_MODE_ONLINE;
    k.high = 150;
    k.low = 50;
    k.omin = 10;
    k.omax = 240;
    rt_init(&core, &b);
    send(&core, p, cfg_payload(&k, tag++, p));
    p[0] = RT_MSG_PID;
    p[1] = tag++;
    rt_putf(p + 2, (float)kp);
    rt_putf(p + 6, (float)ki);
    rt_putf(p + 10, (float)kd);
    rt_putf(p + 14, (float)tf);
    rt_putf(p + 18, (float)tt);
    send(&core, p, RT_PID_LEN);
    simple(&core, RT_MSG_START, tag++);
    drain(&core, &f);
    CHECK_EQ(count_type(&f, RT_MSG_ACK), 3);
    for (i = 0; i < 400; i++) {
        /* y wanders across the setpoint and saturates the output now and then */
        double y = 500.0 + 60.0 * sin(0.05 * i) + (i % 7) * 3.0;
        uint16_t yc = (uint16_t)y;
        double yy = (double)yc, e = 500.0 - yy, v, vs, level;
        int high;
        uint16_t out = rt_tick(&core, yc, 0);
        high = core.relay_high;
        level = high ? 150.0 : 50.0;
        if (i == 0) {
            yprev = yy;
        }
        d = (tf * d - kd * (yy - yprev)) / (tf + dt);
        v = level + kp * e + it + d;
        vs = v < 10.0 ? 10.0 : v > 240.0 ? 240.0 : v;
        it += ki * dt * e + dt / tt * (vs - v);
        yprev = yy;
        /* float32 against double: the rounding of the output may differ by one count */
        CHECK(fabs((double)out - floor(vs + 0.5)) <= 1.0);
        drain(&core, &f);
    }
}

/* a run that ends by itself: returns the reason, with the last output */
static uint8_t run_until_done(const cfg_t *k, uint16_t (*y_of)(int, uint16_t), int max_ticks,
                              int keepalive, uint16_t *last_out, frames_t *f)
{
    rt_board_t b = test_board();
    static rt_board_t keep;
    uint8_t tag = 1;
    uint16_t out = 0;
    int i;
    keep = b;
    rt_init(&core, &keep);
    if (begin(&core, k, &tag) != 0) {
        return 0xFF;
    }
    for (i = 0; i < max_ticks && rt_state(&core) == RT_STATE_RUNNING; i++) {
        out = rt_tick(&core, y_of(i, out), 0);
        if (keepalive) {
            simple(&core, RT_MSG_STATUS, tag++);
        }
        drain(&core, f); /* keeps the queue from filling; the last drain is what we check */
    }
    *last_out = out;
    return rt_reason(&core);
}

static uint16_t y_hot(int i, uint16_t out) { (void)out; return (uint16_t)(400 + 10 * i); }
static uint16_t y_cold(int i, uint16_t out) { (void)out; return (uint16_t)(400 - 10 * i); }
static uint16_t y_flat(int i, uint16_t out) { (void)i; (void)out; return 450; }
static uint16_t y_full(int i, uint16_t out) { (void)out; return i < 5 ? 480 : 1023; }
static uint16_t y_away(int i, uint16_t out) { (void)out; return (uint16_t)(480 - 2 * i); }
static uint16_t y_follows(int i, uint16_t out) { (void)i; return (uint16_t)(out > 100 ? 490 : 470); }
/* rises with the relay on (a response), then turns back down while still on */
static uint16_t y_turns(int i, uint16_t out)
{
    (void)out;
    return (uint16_t)(i < 10 ? 450 + 3 * i : 477 - 3 * (i - 9));
}

static void limits(void)
{
    cfg_t k = default_cfg();
    frames_t f;
    uint16_t out;
    const uint8_t *ev;

    k.pvmax = 600;
    k.safe = 3;
    CHECK_EQ(run_until_done(&k, y_hot, 100, 1, &out, &f), RT_REASON_PV_HIGH);
    CHECK_EQ(out, 3);
    CHECK_EQ(rt_output(&core), 3);
    ev = find_event(&f, RT_EVENT_LIMIT);
    CHECK(ev != NULL);
    if (ev) {
        CHECK_EQ(rt_get32(ev + 6), RT_REASON_PV_HIGH);
        CHECK_EQ(rt_get32(ev + 10), 610); /* the first y above 600 */
    }
    CHECK(find_event(&f, RT_EVENT_DONE) != NULL);
    /* the tripping sample is recorded, with the safe output */
    CHECK_EQ(rt_samples(&core), 22);

    k = default_cfg();
    k.pvmin = 200;
    CHECK_EQ(run_until_done(&k, y_cold, 100, 1, &out, &f), RT_REASON_PV_LOW);
    CHECK_EQ(out, 0);

    k = default_cfg();
    k.saturation = 4;
    CHECK_EQ(run_until_done(&k, y_full, 100, 1, &out, &f), RT_REASON_SATURATED);
    CHECK_EQ(rt_samples(&core), 9); /* y = 1023 at samples 5, 6, 7, 8 */

    /* on at y 450 < 500: y must rise by 5 within 20 samples; it stays flat -> stuck */
    k = default_cfg();
    k.watch = 20;
    k.watch_delta = 5;
    CHECK_EQ(run_until_done(&k, y_flat, 100, 1, &out, &f), RT_REASON_STUCK);
    CHECK_EQ(rt_samples(&core), 21);
    /* on, but y keeps falling by 2 a sample -> runaway */
    CHECK_EQ(run_until_done(&k, y_away, 100, 1, &out, &f), RT_REASON_RUNAWAY);
    /* responded (rose 5 by sample 2), then turned back down 6 while still on: runaway at 11 */
    CHECK_EQ(run_until_done(&k, y_turns, 100, 1, &out, &f), RT_REASON_RUNAWAY);
    CHECK_EQ(rt_samples(&core), 12);
    /* a process that follows the relay at once never trips the watch */
    k.max_samples = 60;
    CHECK_EQ(run_until_done(&k, y_follows, 100, 1, &out, &f), RT_REASON_MAX_TIME);
    CHECK_EQ(rt_samples(&core), 60);
    CHECK_EQ(out, 0);

    k = default_cfg();
    k.cycle_timeout = 30;
    CHECK_EQ(run_until_done(&k, y_flat, 100, 1, &out, &f), RT_REASON_NO_SWITCH);

    /* a reading that repeats exactly for 12 samples: a frozen sensor (samples 0..12) */
    k = default_cfg();
    k.frozen = 12;
    CHECK_EQ(run_until_done(&k, y_flat, 100, 1, &out, &f), RT_REASON_FROZEN);
    CHECK_EQ(rt_samples(&core), 13);
    CHECK_EQ(run_until_done(&k, y_hot, 50, 1, &out, &f), RT_REASON_NONE);

    /* lost host: no frame for 15 samples */
    k = default_cfg();
    k.host_timeout = 15;
    CHECK_EQ(run_until_done(&k, y_follows, 100, 0, &out, &f), RT_REASON_HOST_LOST);
    CHECK_EQ(rt_output(&core), 0);
    CHECK_EQ(rt_samples(&core), 14);
    k.max_samples = 50;
    CHECK_EQ(run_until_done(&k, y_follows, 100, 1, &out, &f), RT_REASON_MAX_TIME);

    /* an overrun ends the run at once */
    k = default_cfg();
    {
        rt_board_t b = test_board();
        uint8_t tag = 1;
        rt_init(&core, &b);
        CHECK_EQ(begin(&core, &k, &tag), 0);
        CHECK_EQ(rt_tick(&core, 450, 0), 200);
        rt_overrun(&core);
        CHECK_EQ(rt_reason(&core), RT_REASON_OVERRUN);
        CHECK_EQ(rt_tick(&core, 450, 0), 0);
    }
}

static void configure_errors(void)
{
    rt_board_t b = test_board();
    cfg_t k;
    uint8_t tag = 1;
    struct { int what; uint8_t err; } cases[] = {
        {0, RT_ERR_MODE}, {1, RT_ERR_PERIOD}, {2, RT_ERR_PERIOD}, {3, RT_ERR_LEVELS},
        {4, RT_ERR_LIMITS}, {5, RT_ERR_LIMITS}, {6, RT_ERR_VALUE}, {7, RT_ERR_VALUE},
        {8, RT_ERR_LIMITS}, {9, RT_ERR_VALUE},
    };
    size_t i;
    for (i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        k = default_cfg();
        switch (cases[i].what) {
        case 0: k.mode = 7; break;
        case 1: k.period = 499; break;
        case 2: k.period = 5000000UL; break;
        case 3: k.high = 250; k.omax = 240; break;
        case 4: k.omin = 100; k.omax = 90; k.high = 95; k.low = 95; break;
        case 5: k.pvmin = 10; k.pvmax = 9; break;
        case 6: k.spf = 0; break;
        case 7: k.hyst_q8 = -1; break;
        case 8: k.safe = 256; break;
        default: k.flags = 0x80; break;
        }
        rt_init(&core, &b);
        CHECK_EQ(begin(&core, &k, &tag), cases[i].err);
        CHECK_EQ(rt_state(&core), RT_STATE_IDLE);
    }
    /* online mode needs its gains before START */
    {
        frames_t f;
        uint8_t p[RT_CFG_LEN];
        k = default_cfg();
        k.mode = RT_MODE_ONLINE;
        rt_init(&core, &b);
        send(&core, p, cfg_payload(&k, tag++, p));
        simple(&core, RT_MSG_START, tag++);
        drain(&core, &f);
        CHECK_EQ(f.n, 2);
        CHECK_EQ(f.p[1][0], RT_MSG_NAK);
        CHECK_EQ(f.p[1][3], RT_ERR_NOT_CONFIGURED);
        CHECK_EQ(f.p[1][4], RT_MSG_PID);
    }
}

/* RESEND first..first+count-1 with `tag`; the replies in `f` */
static void resend_request(rt_core_t *c, uint8_t tag, uint32_t first, uint16_t count, frames_t *f)
{
    uint8_t p[8];
    p[0] = RT_MSG_RESEND;
    p[1] = tag;
    rt_put32(p + 2, first);
    rt_put16(p + 6, count);
    send(c, p, 8);
    drain(c, f);
}

static void duplicates_and_resend(void)
{
    rt_board_t b = test_board();
    cfg_t k = default_cfg();
    uint8_t tag = 1;
    frames_t f;
    int i, got = 0;
    k.spf = 4;
    rt_init(&core, &b);
    CHECK_EQ(begin(&core, &k, &tag), 0); /* START had tag 2 */
    for (i = 0; i < 10; i++) {
        rt_tick(&core, (uint16_t)(400 + i), 0);
    }
    drain(&core, &f);
    /* the START repeated with its tag (its ACK was lost) is acknowledged, not re-run */
    simple(&core, RT_MSG_START, 2);
    drain(&core, &f);
    CHECK_EQ(f.n, 1);
    CHECK_EQ(f.p[0][0], RT_MSG_ACK);
    CHECK_EQ(rt_samples(&core), 10);
    /* a new START while running is refused */
    simple(&core, RT_MSG_START, tag++);
    drain(&core, &f);
    CHECK_EQ(f.p[0][0], RT_MSG_NAK);
    CHECK_EQ(f.p[0][3], RT_ERR_BUSY);
    /* samples 2..6 again: frames [2..5] and [6], then the ACK; 8, 9 are still in the batch */
    resend_request(&core, tag++, 2, 5, &f);
    CHECK_EQ(f.n, 3);
    for (i = 0; i < f.n; i++) {
        if (f.p[i][0] == RT_MSG_SAMPLES) {
            uint32_t first = rt_get32(f.p[i] + 1);
            uint8_t n = f.p[i][5], j;
            for (j = 0; j < n; j++) {
                CHECK_EQ(rt_get16(f.p[i] + 8 + 4 * j), 400 + first + j);
                got++;
            }
        }
    }
    CHECK_EQ(got, 5);
    CHECK_EQ(f.p[f.n - 1][0], RT_MSG_ACK);
    /* samples still in the batch are not sent again (they come by themselves): just ACK */
    resend_request(&core, tag++, 8, 2, &f);
    CHECK_EQ(f.n, 1);
    CHECK_EQ(f.p[0][0], RT_MSG_ACK);
    /* a range wholly older than the history is gone */
    for (i = 0; i < (int)RT_HISTORY + 20; i++) {
        rt_tick(&core, 400, 0);
        drain(&core, &f);
    }
    resend_request(&core, tag++, 3, 5, &f);
    CHECK_EQ(f.n, 1);
    CHECK_EQ(f.p[0][0], RT_MSG_NAK);
    CHECK_EQ(f.p[0][3], RT_ERR_GONE);
}

static void queue_full(void)
{
    /* a host that reads nothing: samples are dropped (and counted), replies still go out */
    rt_board_t b = test_board();
    cfg_t k = default_cfg();
    uint8_t tag = 1;
    frames_t f;
    int i;
    rt_init(&core, &b);
    CHECK_EQ(begin(&core, &k, &tag), 0);
    for (i = 0; i < 200; i++) {
        rt_tick(&core, 400, 0);
    }
    CHECK(core.tx_dropped > 0);
    simple(&core, RT_MSG_STATUS, tag++);
    drain(&core, &f);
    CHECK_EQ(f.p[f.n - 1][0], RT_MSG_STATUSREPLY);
    CHECK_EQ(rt_get32(f.p[f.n - 1] + 4), 200);
    CHECK_EQ(rt_get16(f.p[f.n - 1] + 20), core.tx_dropped);
}

static void logger_and_host_modes(void)
{
    rt_board_t b = test_board();
    cfg_t k = default_cfg();
    uint8_t tag = 1, p[4];
    frames_t f;
    k.mode = RT_MODE_LOGGER;
    k.safe = 9;
    k.u_mid = 512;
    rt_init(&core, &b);
    CHECK_EQ(begin(&core, &k, &tag), 0);
    CHECK_EQ(rt_tick(&core, 400, 900), 9); /* the output stays safe; u is the ADC reading */
    CHECK_EQ(rt_tick(&core, 410, 100), 9);
    drain(&core, &f);
    CHECK_EQ(rt_get16(f.p[1] + 6), 900);
    CHECK(find_event(&f, RT_EVENT_SWITCH) != NULL); /* u crossed 512 */

    k = default_cfg();
    k.mode = RT_MODE_HOST;
    k.omin = 10;
    k.omax = 100;
    rt_init(&core, &b);
    CHECK_EQ(begin(&core, &k, &tag), 0);
    CHECK_EQ(rt_tick(&core, 400, 0), 10); /* host output 0, clamped to 10 */
    p[0] = RT_MSG_SET_OUTPUT;
    p[1] = tag++;
    rt_put16(p + 2, 250);
    send(&core, p, 4);
    CHECK_EQ(rt_tick(&core, 400, 0), 100);
    /* SET_OUTPUT outside host mode is refused */
    k.mode = RT_MODE_RELAY;
    k.high = 90;
    rt_init(&core, &b);
    CHECK_EQ(begin(&core, &k, &tag), 0);
    p[1] = tag++;
    send(&core, p, 4);
    drain(&core, &f);
    CHECK_EQ(f.p[f.n - 1][0], RT_MSG_NAK);
    CHECK_EQ(f.p[f.n - 1][3], RT_ERR_STATE);
}

static void stop_is_safe_and_idempotent(void)
{
    rt_board_t b = test_board();
    cfg_t k = default_cfg();
    uint8_t tag = 1;
    frames_t f;
    k.safe = 5;
    rt_init(&core, &b);
    CHECK_EQ(rt_tick(&core, 400, 0), 0); /* before configuration: the board's default */
    CHECK_EQ(begin(&core, &k, &tag), 0);
    CHECK_EQ(rt_tick(&core, 400, 0), 200);
    simple(&core, RT_MSG_STOP, tag++);
    CHECK_EQ(rt_reason(&core), RT_REASON_HOST_STOP);
    CHECK_EQ(rt_tick(&core, 400, 0), 5);
    simple(&core, RT_MSG_STOP, tag++);
    drain(&core, &f);
    CHECK_EQ(f.p[f.n - 1][0], RT_MSG_ACK);
    CHECK_EQ(rt_state(&core), RT_STATE_DONE);
    /* START again after DONE runs a fresh test from sample 0 */
    simple(&core, RT_MSG_START, tag++);
    CHECK_EQ(rt_state(&core), RT_STATE_RUNNING);
    CHECK_EQ(rt_samples(&core), 0);
}

void test_core(const rt_vectors_t *v)
{
    check_vectors(v);
    relay_hysteresis();
    rest_and_setpoint_from_first();
    pid_law();
    limits();
    configure_errors();
    duplicates_and_resend();
    queue_full();
    logger_and_host_modes();
    stop_is_safe_and_idempotent();
}
