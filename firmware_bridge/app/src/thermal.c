/* The thermal camera's driver (when to read what) and its frames' wire form; the sensor's own
 * arithmetic is mlx90640.c. */
#include "thermal.h"

#include <math.h>
#include <string.h>

#define STATUS_NEW_DATA 0x0008u /* status register bit 3: a subpage is ready (datasheet, table "status register") */
#define STATUS_SUBPAGE 0x0007u  /* bits 0..2: the subpage measured last */

static void set_state(beavis_camera *cam, uint8_t state, uint32_t now_ms)
{
    if (cam->state != state) {
        cam->state = state;
        cam->since_ms = now_ms;
    }
}

void beavis_camera_init(beavis_camera *cam, uint32_t now_ms)
{
    memset(cam, 0, sizeof(*cam));
    cam->state = BEAVIS_THERMAL_I2C_ERROR; /* not configured yet: the first step does it */
    cam->since_ms = now_ms - BEAVIS_THERMAL_RETRY_MS;
}

static uint32_t sum_of(const uint16_t *words, size_t n)
{
    uint32_t s = 2166136261u; /* FNV-1a over the words: cheap, and any change of a pixel changes it */
    for (size_t i = 0; i < n; i++) {
        s = (s ^ words[i]) * 16777619u;
    }
    return s;
}

/* Restore the calibration and set the camera's mode and rate. */
static void configure(beavis_camera *cam, const beavis_i2c *bus, uint32_t now_ms)
{
    static uint16_t eeprom[MLX90640_EEPROM_WORDS]; /* (only while configuring: off the stack of a small task) */
    uint16_t control = 0;
    if (bus->read(bus->ctx, MLX90640_EEPROM_ADDR, eeprom, MLX90640_EEPROM_WORDS) != 0
        || bus->read(bus->ctx, MLX90640_CONTROL_REG, &control, 1) != 0) {
        set_state(cam, BEAVIS_THERMAL_I2C_ERROR, now_ms);
        cam->since_ms = now_ms;
        return;
    }
    if (mlx90640_restore(eeprom, &cam->params) != 0) {
        set_state(cam, BEAVIS_THERMAL_BAD_EEPROM, now_ms);
        cam->since_ms = now_ms;
        return;
    }
    cam->control = mlx90640_control_word(control);
    if (bus->write(bus->ctx, MLX90640_CONTROL_REG, cam->control) != 0) {
        set_state(cam, BEAVIS_THERMAL_I2C_ERROR, now_ms);
        cam->since_ms = now_ms;
        return;
    }
    cam->have = 0;
    cam->ram_sum[0] = cam->ram_sum[1] = 0;
    set_state(cam, BEAVIS_THERMAL_STARTING, now_ms);
    cam->since_ms = now_ms;
}

/* A subpage the status register says is ready: read, acknowledge, compute. 1 if the frame is whole. */
static int take_subpage(beavis_camera *cam, const beavis_i2c *bus, uint16_t status, uint32_t now_ms)
{
    if (bus->read(bus->ctx, MLX90640_RAM_ADDR, cam->ram, MLX90640_RAM_WORDS) != 0
        || bus->write(bus->ctx, MLX90640_STATUS_REG, (uint16_t)(status & ~STATUS_NEW_DATA)) != 0) {
        set_state(cam, BEAVIS_THERMAL_I2C_ERROR, now_ms);
        return 0;
    }
    int subpage = (status & STATUS_SUBPAGE) ? 1 : 0;
    uint32_t sum = sum_of(cam->ram, MLX90640_RAM_WORDS);
    if (sum == cam->ram_sum[subpage]) {
        set_state(cam, BEAVIS_THERMAL_STUCK, now_ms);
        return 0;
    }
    cam->ram_sum[subpage] = sum;
    float ta_c = 0.0f;
    if (mlx90640_subpage(&cam->params, cam->ram, subpage, cam->control, cam->celsius, &ta_c) != 0) {
        cam->have = 0; /* half a frame of the wrong temperatures is not sent */
        set_state(cam, BEAVIS_THERMAL_BAD_FRAME, now_ms);
        return 0;
    }
    cam->since_ms = now_ms;
    cam->have |= (uint8_t)(1u << subpage);
    if (cam->have != 3u) {
        return 0;
    }
    cam->have = 0;
    set_state(cam, BEAVIS_THERMAL_OK, now_ms);
    return 1;
}

int beavis_camera_step(beavis_camera *cam, const beavis_i2c *bus, uint32_t now_ms)
{
    uint8_t s = cam->state;
    if (s == BEAVIS_THERMAL_OFF) {
        return 0;
    }
    if (s == BEAVIS_THERMAL_I2C_ERROR || s == BEAVIS_THERMAL_BAD_EEPROM) {
        if (now_ms - cam->since_ms >= BEAVIS_THERMAL_RETRY_MS) {
            configure(cam, bus, now_ms);
        }
        return 0;
    }
    uint16_t status = 0;
    if (bus->read(bus->ctx, MLX90640_STATUS_REG, &status, 1) != 0) {
        set_state(cam, BEAVIS_THERMAL_I2C_ERROR, now_ms);
        return 0;
    }
    if (status & STATUS_NEW_DATA) {
        return take_subpage(cam, bus, status, now_ms);
    }
    if (s == BEAVIS_THERMAL_STUCK && now_ms - cam->since_ms >= BEAVIS_THERMAL_RETRY_MS) {
        configure(cam, bus, now_ms); /* (a sensor that stopped may start again once set up afresh) */
    } else if (s != BEAVIS_THERMAL_STUCK && now_ms - cam->since_ms >= BEAVIS_THERMAL_STUCK_MS) {
        set_state(cam, BEAVIS_THERMAL_STUCK, now_ms);
        cam->have = 0;
    }
    return 0;
}

/* --- the wire form ------------------------------------------------------------------------- */

size_t beavis_thermal_encode(const float celsius[BEAVIS_THERMAL_PIXELS], uint8_t raw[BEAVIS_THERMAL_FRAME_BYTES])
{
    /* The same arithmetic, in double, as protocols.appchannel.thermal_chunks, so that both give
     * the same bytes for the same frame (tests/unit/firmware_bridge/test_app_core.py). */
    double lo = INFINITY, hi = -INFINITY;
    for (size_t i = 0; i < BEAVIS_THERMAL_PIXELS; i++) {
        double t = (double)celsius[i];
        if (!isfinite(t)) {
            return 0;
        }
        lo = t < lo ? t : lo;
        hi = t > hi ? t : hi;
    }
    double lo_cc = floor(lo * 100.0);
    lo_cc = lo_cc < -32768.0 ? -32768.0 : lo_cc > 32767.0 ? 32767.0 : lo_cc;
    double step_mc = ceil((hi - lo_cc / 100.0) / 255.0 * 1000.0);
    step_mc = step_mc < 1.0 ? 1.0 : step_mc > BEAVIS_THERMAL_MAX_STEP_MC ? BEAVIS_THERMAL_MAX_STEP_MC : step_mc;
    int16_t lo16 = (int16_t)lo_cc;
    uint16_t step16 = (uint16_t)step_mc;
    raw[0] = (uint8_t)((uint16_t)lo16 & 0xFFu);
    raw[1] = (uint8_t)((uint16_t)lo16 >> 8);
    raw[2] = (uint8_t)(step16 & 0xFFu);
    raw[3] = (uint8_t)(step16 >> 8);
    double base = lo_cc / 100.0, step = step_mc / 1000.0;
    for (size_t i = 0; i < BEAVIS_THERMAL_PIXELS; i++) {
        double code = rint(((double)celsius[i] - base) / step);
        raw[4 + i] = (uint8_t)(code < 0.0 ? 0.0 : code > 255.0 ? 255.0 : code);
    }
    return BEAVIS_THERMAL_FRAME_BYTES;
}

void beavis_thermal_queue(beavis_thermal_out *out, const uint8_t raw[BEAVIS_THERMAL_FRAME_BYTES])
{
    if (out->next < out->count) {
        out->replaced++;
    }
    memcpy(out->raw, raw, BEAVIS_THERMAL_FRAME_BYTES);
    out->crc = beavis_crc32(raw, BEAVIS_THERMAL_FRAME_BYTES);
    out->frame_id = (uint16_t)out->frames;
    out->count = (uint8_t)((BEAVIS_THERMAL_FRAME_BYTES + BEAVIS_CHUNK_PAYLOAD - 1) / BEAVIS_CHUNK_PAYLOAD);
    out->next = 0;
    out->frames++;
}

size_t beavis_thermal_chunk(beavis_thermal_out *out, uint8_t packet[30])
{
    if (out->next >= out->count) {
        return 0;
    }
    size_t at = (size_t)out->next * BEAVIS_CHUNK_PAYLOAD;
    size_t n = BEAVIS_THERMAL_FRAME_BYTES - at < BEAVIS_CHUNK_PAYLOAD ? BEAVIS_THERMAL_FRAME_BYTES - at
                                                                      : BEAVIS_CHUNK_PAYLOAD;
    /* [0x20, frame id u16, index u8, count u8, crc u32, payload]: protocols.appchannel.ThermalFrameChunk */
    packet[0] = 0x20;
    packet[1] = (uint8_t)(out->frame_id & 0xFFu);
    packet[2] = (uint8_t)(out->frame_id >> 8);
    packet[3] = out->next;
    packet[4] = out->count;
    for (int b = 0; b < 4; b++) {
        packet[5 + b] = (uint8_t)(out->crc >> (8 * b));
    }
    memcpy(packet + 9, out->raw + at, n);
    out->next++;
    return 9 + n;
}

uint32_t beavis_crc32(const uint8_t *data, size_t len)
{
    /* Bit by bit, no table: 4 frames a second do not need one, and a table is 1 kB of flash. */
    uint32_t crc = 0xFFFFFFFFu;
    for (size_t i = 0; i < len; i++) {
        crc ^= data[i];
        for (int k = 0; k < 8; k++) {
            crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
        }
    }
    return ~crc;
}
