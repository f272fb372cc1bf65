/* ATmega328P board (Arduino Uno/Nano at 16 MHz): the relaytune firmware core on real pins.
 *
 *   A0 (ADC0)   process value y                      0..Vcc, 10 bits
 *   A1 (ADC1)   relay output u of an external relay  0..Vcc, 10 bits (logger mode)
 *   D6 (OC0A)   output: 8-bit PWM at 62.5 kHz; code 0 is a hard low (no PWM spike)
 *   D7          high while the output is above half scale (an SSR or a LED)
 *   D13 (LED)   on while a test runs
 *   UART0       500000 baud 8N1 (U2X: UBRR 3, exact at 16 MHz)
 *
 * Timer1 (CTC) ticks at the sample period and starts the conversion of y; the ADC interrupt
 * converts u next and hands both to the main loop, which runs the core and sets the output.
 * A tick that arrives before the previous sample was consumed is an overrun: the core ends
 * the run in the safe state (the sample times would no longer be k * period).
 */
#include <avr/interrupt.h>
#include <avr/io.h>

#include "rt_core.h"

#ifndef F_CPU
#define F_CPU 16000000UL
#endif
#ifndef RT_BAUD
#define RT_BAUD 500000UL
#endif
#define ADMUX_REF (1 << REFS0) /* AVcc reference */
#define CH_Y 0
#define CH_U 1

static rt_core_t core;
static rt_board_t board;

static volatile uint8_t rx_buf[64];
static volatile uint8_t rx_head, rx_tail;
static volatile uint16_t adc_y, adc_u;
static volatile uint8_t adc_phase, sample_ready, overrun;

ISR(USART_RX_vect)
{
    uint8_t b = UDR0;
    uint8_t next = (uint8_t)((rx_head + 1u) & (sizeof rx_buf - 1u));
    if (next != rx_tail) { /* a full ring drops the byte; the CRC tells the core */
        rx_buf[rx_head] = b;
        rx_head = next;
    }
}

ISR(USART_UDRE_vect)
{
    uint8_t b;
    if (rt_tx_pop(&core, &b)) {
        UDR0 = b;
    } else {
        UCSR0B &= (uint8_t)~(1 << UDRIE0);
    }
}

ISR(TIMER1_COMPA_vect)
{
    if (adc_phase != 0 || sample_ready) {
        overrun = 1;
        return;
    }
    ADMUX = ADMUX_REF | CH_Y;
    adc_phase = 1;
    ADCSRA |= (1 << ADSC);
}

ISR(ADC_vect)
{
    if (adc_phase == 1) {
        adc_y = ADC;
        ADMUX = ADMUX_REF | CH_U;
        adc_phase = 2;
        ADCSRA |= (1 << ADSC);
    } else {
        adc_u = ADC;
        adc_phase = 0;
        sample_ready = 1;
    }
}

/* Timer1 CTC at exactly `period_us`: the smallest prescaler whose count is a whole number. */
static int set_period(uint32_t period_us, void *ctx)
{
    static const uint16_t presc[5] = {1, 8, 64, 256, 1024};
    static const uint8_t bits[5] = {1, 2, 3, 4, 5};
    uint32_t cycles = period_us * (F_CPU / 1000000UL);
    uint8_t i;
    (void)ctx;
    for (i = 0; i < 5; i++) {
        if (cycles % presc[i] == 0 && cycles / presc[i] <= 65536UL) {
            uint8_t sreg = SREG;
            cli();
            TCCR1B = (1 << WGM12);
            OCR1A = (uint16_t)(cycles / presc[i] - 1u);
            TCNT1 = 0;
            TCCR1B = (uint8_t)((1 << WGM12) | bits[i]);
            SREG = sreg;
            return 1;
        }
    }
    return 0;
}

static void pwm_set(uint16_t out)
{
    if (out == 0) {
        TCCR0A &= (uint8_t)~(1 << COM0A1); /* fast PWM leaves a spike at 0: drive low */
        PORTD &= (uint8_t)~(1 << PD6);
    } else {
        OCR0A = (uint8_t)(out > 255 ? 255 : out);
        TCCR0A |= (1 << COM0A1);
    }
    if (out > 127) {
        PORTD |= (1 << PD7);
    } else {
        PORTD &= (uint8_t)~(1 << PD7);
    }
}

static void board_init(void)
{
    uint8_t i;
    const char name[] = "avr328p";
    for (i = 0; i < RT_BOARD_NAME_LEN; i++) {
        board.name[i] = i < sizeof name ? name[i] : 0;
    }
    board.y_max = 1023;
    board.u_adc_max = 1023;
    board.out_max = 255;
    board.safe_default = 0;
    board.min_period_us = 500;      /* two conversions (208 us) plus the core */
    board.max_period_us = 4194304UL; /* 65536 * 1024 / 16 MHz */
    board.features = RT_FEAT_PID | RT_FEAT_LOGGER | RT_FEAT_HOST | RT_FEAT_RESEND;
    board.y_scale = 5.0f / 1024.0f; /* volts per code at Vcc = 5 V */
    board.y_offset = 0.0f;
    board.out_scale = 5.0f / 255.0f; /* mean PWM voltage per code */
    board.out_offset = 0.0f;
    board.ua_scale = 5.0f / 1024.0f;
    board.ua_offset = 0.0f;
    board.set_period = set_period;
    board.ctx = 0;

    DDRD |= (1 << PD6) | (1 << PD7);
    DDRB |= (1 << PB5);
    PORTD &= (uint8_t)~((1 << PD6) | (1 << PD7));
    TCCR0A = (1 << WGM01) | (1 << WGM00); /* fast PWM, output disconnected until used */
    TCCR0B = (1 << CS00);

    UBRR0 = (uint16_t)(F_CPU / (8UL * RT_BAUD) - 1u);
    UCSR0A = (1 << U2X0);
    UCSR0C = (1 << UCSZ01) | (1 << UCSZ00);
    UCSR0B = (1 << RXEN0) | (1 << TXEN0) | (1 << RXCIE0);

    ADMUX = ADMUX_REF | CH_Y;
    ADCSRA = (1 << ADEN) | (1 << ADIE) | (1 << ADPS2) | (1 << ADPS1) | (1 << ADPS0);
    DIDR0 = (1 << ADC0D) | (1 << ADC1D);

    TIMSK1 = (1 << OCIE1A);
    (void)set_period(10000UL, 0); /* 100 Hz until configured: STATUS shows live readings */
}

int main(void)
{
    board_init();
    rt_init(&core, &board);
    pwm_set(core.output);
    sei();
    for (;;) {
        while (rx_tail != rx_head) {
            uint8_t b = rx_buf[rx_tail];
            rx_tail = (uint8_t)((rx_tail + 1u) & (sizeof rx_buf - 1u));
            rt_rx_byte(&core, b);
        }
        if (sample_ready) {
            uint16_t y, u, out;
            uint8_t missed;
            cli();
            y = adc_y;
            u = adc_u;
            missed = overrun;
            overrun = 0;
            sample_ready = 0;
            sei();
            if (missed) {
                rt_overrun(&core);
            }
            out = rt_tick(&core, y, u);
            pwm_set(out);
            if (rt_state(&core) == RT_STATE_RUNNING) {
                PORTB |= (1 << PB5);
            } else {
                PORTB &= (uint8_t)~(1 << PB5);
            }
        }
        if (rt_tx_pending(&core)) {
            UCSR0B |= (1 << UDRIE0);
        }
    }
}
