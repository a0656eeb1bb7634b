/* The downward thermal camera: an MLX90640 read over I2C as its datasheet says, and its frames
 * cut into the app channel's ThermalFrameChunks (protocols/appchannel.py, `thermal_chunks`).
 *
 * The camera runs at 8 Hz a subpage, so a whole frame (both subpages of the chess pattern) comes
 * 4 times a second; temperatures are computed on board (mlx90640.c) so that the radio carries
 * one byte a pixel, 37 chunks a frame, as it did before the app was C.
 */
#ifndef BEAVIS_THERMAL_H
#define BEAVIS_THERMAL_H

#include <stddef.h>
#include <stdint.h>

#include "mlx90640.h"

#define BEAVIS_THERMAL_ROWS 24
#define BEAVIS_THERMAL_COLS 32
#define BEAVIS_THERMAL_PIXELS (BEAVIS_THERMAL_ROWS * BEAVIS_THERMAL_COLS)
#define BEAVIS_THERMAL_FRAME_BYTES (4 + BEAVIS_THERMAL_PIXELS) /* coldest pixel, code step, a byte a pixel */
#define BEAVIS_CHUNK_PAYLOAD 21                                /* 30 - type byte - 8-byte head */
#define BEAVIS_THERMAL_MAX_STEP_MC 500                         /* never coarser than 0.5 C a code */
#define BEAVIS_THERMAL_STUCK_MS 1000u   /* no new subpage for this long: the camera is stuck */
#define BEAVIS_THERMAL_RETRY_MS 2000u   /* a camera in error is tried again this often */

/* What the camera is doing (log beavis.thermal); every state past STARTING is an error. */
enum beavis_thermal_state {
    BEAVIS_THERMAL_OK = 0,        /* frames coming */
    BEAVIS_THERMAL_OFF = 1,       /* no camera fitted */
    BEAVIS_THERMAL_STARTING = 2,  /* configured, no whole frame yet */
    BEAVIS_THERMAL_I2C_ERROR = 3, /* the sensor does not answer */
    BEAVIS_THERMAL_BAD_EEPROM = 4,/* its calibration cannot be a real one */
    BEAVIS_THERMAL_STUCK = 5,     /* no new subpage, or the same one again */
    BEAVIS_THERMAL_BAD_FRAME = 6  /* a subpage whose temperatures cannot be right */
};

/* The 16-bit register access the glue provides: 0 on success. */
typedef struct {
    int (*read)(void *ctx, uint16_t reg, uint16_t *words, uint16_t n);
    int (*write)(void *ctx, uint16_t reg, uint16_t word);
    void *ctx;
} beavis_i2c;

typedef struct {
    mlx90640_params params;
    uint16_t ram[MLX90640_RAM_WORDS];
    uint32_t ram_sum[2];          /* each subpage's last RAM, summed: the same twice is a stuck sensor */
    float celsius[BEAVIS_THERMAL_PIXELS];
    uint16_t control;
    uint8_t state;
    uint8_t have;                 /* bit s: subpage s is in this frame */
    uint32_t since_ms;            /* when the state last changed or data last came */
} beavis_camera;

/* The frame in flight on the radio. */
typedef struct {
    uint8_t raw[BEAVIS_THERMAL_FRAME_BYTES];
    uint32_t crc;
    uint16_t frame_id;
    uint8_t count, next;          /* chunks in the frame, the next to send (next == count: all sent) */
    uint32_t frames, replaced;    /* frames queued; frames replaced before their last chunk went */
} beavis_thermal_out;

void beavis_camera_init(beavis_camera *cam, uint32_t now_ms);

/* Advance the camera: configure it, poll it, read a subpage that is ready. Returns 1 when
 * `celsius` holds a whole new frame; the state says what went wrong otherwise. */
int beavis_camera_step(beavis_camera *cam, const beavis_i2c *bus, uint32_t now_ms);

/* A frame (deg C) as the wire's bytes: the coldest pixel in centi-degrees, the code step in
 * milli-degrees, a code a pixel. 0 if a pixel is not a finite temperature (nothing is made up). */
size_t beavis_thermal_encode(const float celsius[BEAVIS_THERMAL_PIXELS], uint8_t raw[BEAVIS_THERMAL_FRAME_BYTES]);

/* Queue a frame's bytes (replacing one not yet all sent), and the next chunk of it as a packet. */
void beavis_thermal_queue(beavis_thermal_out *out, const uint8_t raw[BEAVIS_THERMAL_FRAME_BYTES]);
size_t beavis_thermal_chunk(beavis_thermal_out *out, uint8_t packet[30]);

/* zlib's CRC-32, as the station checks each frame (protocols.appchannel uses zlib.crc32). */
uint32_t beavis_crc32(const uint8_t *data, size_t len);

#endif
