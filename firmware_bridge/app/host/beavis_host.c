/* The emulator's glue: the core and the camera driver as a shared library that
 * firmware_bridge/app_core.py loads with ctypes. The emulator owns the clock and the I/O, as the
 * firmware does on the vehicle: it calls in with each packet and each 10 ms tick, answers the
 * camera's I2C reads from its emulated MLX90640, and sends what the core queues. */
#include <stddef.h>
#include <stdint.h>

#include "beavis_core.h"

typedef int (*beavis_i2c_read)(void *ctx, uint16_t reg, uint16_t *words, uint16_t n);
typedef int (*beavis_i2c_write)(void *ctx, uint16_t reg, uint16_t word);

typedef struct {
    beavis_core core;
    beavis_camera camera;
    beavis_i2c bus;
    int camera_fitted;
} beavis_host;

/* What the emulator reads back each tick; firmware_bridge/app_core.py mirrors it and checks its size. */
typedef struct {
    uint32_t malformed;
    uint32_t frames;
    uint32_t outbox_dropped;
    uint16_t motors[4];
    uint16_t last_seq;
    uint16_t watchdog_ms;
    uint8_t armed;
    uint8_t watchdog_tripped;
    uint8_t stop_override;
    uint8_t thermal;
    uint8_t motor_mask;
    uint8_t thermal_every;
} beavis_view;

size_t beavis_host_size(void) { return sizeof(beavis_host); }
size_t beavis_view_size(void) { return sizeof(beavis_view); }

void beavis_host_init(beavis_host *h, int camera_fitted, beavis_i2c_read read, beavis_i2c_write write)
{
    beavis_init(&h->core);
    beavis_camera_init(&h->camera, 0);
    h->bus.read = read;
    h->bus.write = write;
    h->bus.ctx = h;
    h->camera_fitted = camera_fitted && read != NULL && write != NULL;
}

void beavis_host_receive(beavis_host *h, const uint8_t *data, size_t len, uint32_t now_ms)
{
    beavis_receive(&h->core, data, len, now_ms);
}

void beavis_host_tick(beavis_host *h, uint32_t now_ms, uint8_t pm_state)
{
    beavis_tick(&h->core, now_ms, pm_state);
}

void beavis_host_camera(beavis_host *h, uint32_t now_ms)
{
    if (h->camera_fitted) {
        beavis_thermal_update(&h->core, &h->camera, beavis_camera_step(&h->camera, &h->bus, now_ms));
    }
}

size_t beavis_host_next(beavis_host *h, uint8_t out[BEAVIS_MTU])
{
    size_t n = beavis_peek(&h->core, out);
    beavis_pop(&h->core);
    return n;
}

size_t beavis_host_console(beavis_host *h, char *out, size_t size)
{
    return beavis_console_take(&h->core, out, size);
}

/* The camera's latest temperatures (deg C, row-major), as its driver computed them. */
void beavis_host_celsius(const beavis_host *h, float out[BEAVIS_THERMAL_PIXELS])
{
    for (int i = 0; i < BEAVIS_THERMAL_PIXELS; i++) {
        out[i] = h->camera.celsius[i];
    }
}

size_t beavis_host_encode(const float celsius[BEAVIS_THERMAL_PIXELS], uint8_t raw[BEAVIS_THERMAL_FRAME_BYTES])
{
    return beavis_thermal_encode(celsius, raw);
}

void beavis_host_set_watchdog_ms(beavis_host *h, uint16_t ms) { h->core.watchdog_ms = ms; }
void beavis_host_set_thermal_every(beavis_host *h, uint8_t every) { h->core.thermal_every = every; }

void beavis_host_view(const beavis_host *h, beavis_view *v)
{
    const beavis_core *c = &h->core;
    v->malformed = c->malformed;
    v->frames = c->frames.frames;
    v->outbox_dropped = c->outbox_dropped;
    for (int i = 0; i < 4; i++) {
        v->motors[i] = c->motors[i];
    }
    v->last_seq = c->last_seq;
    v->watchdog_ms = c->watchdog_ms;
    v->armed = c->armed;
    v->watchdog_tripped = c->watchdog_tripped;
    v->stop_override = c->stop_override;
    v->thermal = c->thermal;
    v->motor_mask = beavis_motor_mask(c);
    v->thermal_every = c->thermal_every;
}
