/* The BEAVIS app's decisions: commands, watchdog, arming, battery, status. See beavis_core.h. */
#include "beavis_core.h"

#include <math.h>
#include <string.h>

static uint16_t u16_at(const uint8_t *p)
{
    return (uint16_t)(p[0] | (p[1] << 8));
}

/* IEEE 754 half precision, as Python's struct "e" packs FaultInject.health. */
static float half_to_float(uint16_t h)
{
    int exponent = (h >> 10) & 0x1F;
    int mantissa = h & 0x3FF;
    float v;
    if (exponent == 0) {
        v = ldexpf((float)mantissa, -24);
    } else if (exponent == 31) {
        v = mantissa ? NAN : INFINITY;
    } else {
        v = ldexpf((float)(mantissa | 0x400), exponent - 25);
    }
    return (h & 0x8000u) ? -v : v;
}

static void queue_packet(beavis_core *c, const uint8_t *bytes, size_t len)
{
    if (c->outbox_count >= BEAVIS_OUTBOX || len > BEAVIS_MTU) {
        c->outbox_dropped++;
        return;
    }
    beavis_packet *p = &c->outbox[(c->outbox_head + c->outbox_count) % BEAVIS_OUTBOX];
    memcpy(p->bytes, bytes, len);
    p->len = (uint8_t)len;
    c->outbox_count++;
}

static void say(beavis_core *c, const char *text)
{
    size_t room = BEAVIS_CONSOLE_BYTES - 1u - c->console_len;
    size_t n = strlen(text);
    n = n < room ? n : room;
    memcpy(c->console + c->console_len, text, n);
    c->console_len = (uint16_t)(c->console_len + n);
    c->console[c->console_len] = '\0';
}

void beavis_init(beavis_core *c)
{
    memset(c, 0, sizeof(*c));
    c->watchdog_ms = BEAVIS_WATCHDOG_MS_DEFAULT;
    c->thermal_every = 1;
    c->thermal = BEAVIS_THERMAL_OFF;
    for (int i = 0; i < 4; i++) {
        c->health[i] = 1.0f;
    }
}

/* [0x10, armed, watchdog, motor mask, last seq u16, firmware version u16] */
uint8_t beavis_motor_mask(const beavis_core *c)
{
    uint8_t mask = 0;
    for (int i = 0; i < 4; i++) {
        mask = (uint8_t)(mask | ((c->health[i] > 0.0f ? 1u : 0u) << i));
    }
    return mask;
}

static void queue_status(beavis_core *c)
{
    const uint8_t s[BEAVIS_VEHICLE_STATUS_BYTES] = {
        BEAVIS_VEHICLE_STATUS, c->armed, c->watchdog_tripped, beavis_motor_mask(c),
        (uint8_t)(c->last_seq & 0xFFu), (uint8_t)(c->last_seq >> 8),
        (uint8_t)(BEAVIS_FIRMWARE_VERSION & 0xFFu), (uint8_t)(BEAVIS_FIRMWARE_VERSION >> 8)};
    queue_packet(c, s, sizeof(s));
}

/* [0x01, seq u16, flags u8, m1..m4 u16] */
static void motor_command(beavis_core *c, const uint8_t *d, uint32_t now_ms)
{
    c->last_seq = u16_at(d + 1);
    c->last_command_ms = now_ms;
    c->watchdog_tripped = 0;
    if (d[3] & BEAVIS_FLAG_EMERGENCY) {
        c->armed = 0;
    }
    for (int i = 0; i < 4; i++) {
        c->commanded[i] = u16_at(d + 4 + 2 * i);
    }
}

/* [0x05, motor u8, health fp16]: motor 1..4 keeps `health` of its thrust; motor 0 clears them all.
 * 0 if the fields are out of range. */
static int fault_inject(beavis_core *c, const uint8_t *d)
{
    uint8_t motor = d[1];
    float health = half_to_float(u16_at(d + 2));
    if (motor > 4 || !isfinite(health) || health < 0.0f || health > 1.0f) {
        return 0;
    }
    for (int i = 0; i < 4; i++) {
        if (motor == 0) {
            c->health[i] = 1.0f;
        } else if (i == motor - 1) {
            c->health[i] = health;
        }
    }
    return 1;
}

/* 1 if `d` is a whole, well-formed command, which is then carried out. */
static int command(beavis_core *c, const uint8_t *d, size_t len, uint32_t now_ms)
{
    switch (d[0]) {
    case BEAVIS_MOTOR_COMMAND:
        if (len != BEAVIS_MOTOR_COMMAND_BYTES) {
            return 0;
        }
        motor_command(c, d, now_ms);
        return 1;
    case BEAVIS_ARM:
    case BEAVIS_DISARM:
    case BEAVIS_EMERGENCY_STOP:
        if (len != BEAVIS_SEQ_COMMAND_BYTES) {
            return 0;
        }
        c->armed = d[0] == BEAVIS_ARM && c->pm != BEAVIS_PM_SHUTDOWN;
        c->last_seq = u16_at(d + 1);
        break;
    case BEAVIS_FAULT_INJECT:
        if (len != BEAVIS_FAULT_INJECT_BYTES || !fault_inject(c, d)) {
            return 0;
        }
        break;
    default: /* a type the vehicle sends, or none at all */
        return 0;
    }
    queue_status(c);
    return 1;
}

void beavis_receive(beavis_core *c, const uint8_t *data, size_t len, uint32_t now_ms)
{
    if (data == NULL || len < 1 || len > BEAVIS_MTU || !command(c, data, len, now_ms)) {
        c->malformed++;
    }
}

static int any_commanded(const beavis_core *c)
{
    return (c->commanded[0] | c->commanded[1] | c->commanded[2] | c->commanded[3]) != 0;
}

void beavis_tick(beavis_core *c, uint32_t now_ms, uint8_t pm_state)
{
    c->now_ms = now_ms;
    c->pm = pm_state;
    /* The watchdog: motors stop watchdog_ms after the last command, whatever the host says. */
    if (any_commanded(c) && now_ms - c->last_command_ms >= c->watchdog_ms) {
        c->watchdog_tripped = 1;
        memset(c->commanded, 0, sizeof(c->commanded));
    }
    /* The battery: a shut-down cell stops the motors and the firmware's own override. */
    c->stop_override = pm_state == BEAVIS_PM_SHUTDOWN;
    if (c->stop_override) {
        c->armed = 0;
    }
    if (pm_state == BEAVIS_PM_LOW && !c->warned_low) {
        c->warned_low = 1;
        say(c, "WARNING: battery low\n");
    }
    for (int i = 0; i < 4; i++) {
        /* Thrust grows with the square of a motor's PWM: sqrt(health) of it leaves health of the thrust. */
        float pwm = c->armed ? (float)c->commanded[i] * sqrtf(c->health[i]) : 0.0f;
        c->motors[i] = (uint16_t)(pwm + 0.5f);
    }
    for (unsigned k = 0; k < BEAVIS_THERMAL_CHUNKS_PER_TICK; k++) {
        uint8_t chunk[BEAVIS_MTU];
        size_t n = beavis_thermal_chunk(&c->frames, chunk);
        if (n == 0) {
            break;
        }
        queue_packet(c, chunk, n);
    }
}

size_t beavis_peek(const beavis_core *c, uint8_t out[BEAVIS_MTU])
{
    if (c->outbox_count == 0) {
        return 0;
    }
    const beavis_packet *p = &c->outbox[c->outbox_head];
    memcpy(out, p->bytes, p->len);
    return p->len;
}

void beavis_pop(beavis_core *c)
{
    if (c->outbox_count > 0) {
        c->outbox_head = (uint8_t)((c->outbox_head + 1u) % BEAVIS_OUTBOX);
        c->outbox_count--;
    }
}

static const char *thermal_error(uint8_t state)
{
    switch (state) {
    case BEAVIS_THERMAL_I2C_ERROR: return "thermal camera: no answer on I2C\n";
    case BEAVIS_THERMAL_BAD_EEPROM: return "thermal camera: its EEPROM holds no calibration\n";
    case BEAVIS_THERMAL_STUCK: return "thermal camera: stuck, no new frame\n";
    case BEAVIS_THERMAL_BAD_FRAME: return "thermal camera: a frame out of range, not sent\n";
    default: return NULL;
    }
}

static void thermal_state(beavis_core *c, uint8_t state)
{
    c->thermal = state;
    const char *error = thermal_error(state);
    if (state == BEAVIS_THERMAL_OK) {
        c->thermal_said = 0;
    } else if (error != NULL && c->thermal_said != state) {
        c->thermal_said = state;
        say(c, error);
    }
}

void beavis_thermal_update(beavis_core *c, const beavis_camera *cam, int whole)
{
    uint8_t raw[BEAVIS_THERMAL_FRAME_BYTES];
    if (!whole) {
        thermal_state(c, cam->state);
    } else if (beavis_thermal_encode(cam->celsius, raw) == 0) {
        thermal_state(c, BEAVIS_THERMAL_BAD_FRAME);
    } else {
        uint8_t every = c->thermal_every == 0u ? 1u : c->thermal_every;
        every = every > BEAVIS_THERMAL_EVERY_MAX ? BEAVIS_THERMAL_EVERY_MAX : every;
        if (++c->thermal_skipped >= every) { /* one in `every` whole frames goes out */
            c->thermal_skipped = 0;
            beavis_thermal_queue(&c->frames, raw);
        }
        thermal_state(c, BEAVIS_THERMAL_OK);
    }
}

size_t beavis_console_take(beavis_core *c, char *out, size_t size)
{
    if (size == 0) {
        return 0;
    }
    size_t n = c->console_len < size - 1 ? c->console_len : size - 1;
    memcpy(out, c->console, n);
    out[n] = '\0';
    c->console_len = 0;
    c->console[0] = '\0';
    return n;
}
