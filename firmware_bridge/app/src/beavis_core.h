/* The BEAVIS app's portable core: everything the vehicle decides, in plain C99.
 *
 * It holds the app channel's commands (protocols/appchannel.py is the station's side of the same
 * bytes), the motor watchdog, arming and the battery's safety, the wireless motor disable of the
 * paper (FaultInject), the vehicle's status replies and the thermal camera's frames cut into
 * chunks. It owns no time, no task and no I/O: a glue file per target feeds it packets and a
 * clock, gives it the power manager's state, and sends what it queues. The Crazyflie's glue is
 * beavis_app.c; the emulator's is host/beavis_host.c, loaded by firmware_bridge/app_core.py.
 */
#ifndef BEAVIS_CORE_H
#define BEAVIS_CORE_H

#include <stddef.h>
#include <stdint.h>

#include "thermal.h"

#define BEAVIS_FIRMWARE_VERSION 0x0100u /* major << 8 | minor: the BEAVIS app 1.0 */
#define BEAVIS_MTU 30u                  /* an app-channel packet, as the station sends them */
#define BEAVIS_WATCHDOG_MS_DEFAULT 300u
#define BEAVIS_THERMAL_EVERY_MAX 8u /* thermEvery above this counts as this: half a frame a second at 4 Hz */
#define BEAVIS_OUTBOX 16u               /* packets queued for the radio */
#define BEAVIS_CONSOLE_BYTES 192u
#define BEAVIS_THERMAL_CHUNKS_PER_TICK 2u /* a 37-chunk frame goes out in 19 of the 25 ticks before the next */

/* The app channel's message types (protocols/appchannel.py: the `TYPE` of each class). */
enum beavis_type {
    BEAVIS_MOTOR_COMMAND = 0x01,
    BEAVIS_ARM = 0x02,
    BEAVIS_DISARM = 0x03,
    BEAVIS_EMERGENCY_STOP = 0x04,
    BEAVIS_FAULT_INJECT = 0x05,
    BEAVIS_VEHICLE_STATUS = 0x10,
    BEAVIS_THERMAL_CHUNK = 0x20
};

/* Each message's whole length in bytes, type byte included (a chunk: its head and 1..21 bytes). */
enum beavis_size {
    BEAVIS_MOTOR_COMMAND_BYTES = 12,
    BEAVIS_SEQ_COMMAND_BYTES = 3,
    BEAVIS_FAULT_INJECT_BYTES = 4,
    BEAVIS_VEHICLE_STATUS_BYTES = 8,
    BEAVIS_CHUNK_HEAD_BYTES = 9
};

#define BEAVIS_FLAG_EMERGENCY 0x01u /* MotorCommand.flags: stop and disarm */

/* The power manager's state, as the firmware's pm.state log variable numbers it. */
enum beavis_pm { BEAVIS_PM_BATTERY = 0, BEAVIS_PM_CHARGING = 1, BEAVIS_PM_CHARGED = 2, BEAVIS_PM_LOW = 3,
                 BEAVIS_PM_SHUTDOWN = 4 };

typedef struct {
    uint8_t bytes[BEAVIS_MTU];
    uint8_t len;
} beavis_packet;

typedef struct {
    /* What the station reads (log variables and params of group `beavis`). */
    uint16_t watchdog_ms;      /* param beavis.watchdogMs: motors stop this long after the last command */
    uint8_t thermal_every;     /* param beavis.thermEvery: one whole frame sent in this many (the station
                                * lowers the camera's share where vehicles share a radio); 0 counts as 1 */
    uint16_t last_seq;         /* log beavis.seq: the last command applied */
    uint8_t watchdog_tripped;  /* log beavis.watchdog */
    uint32_t malformed;        /* log beavis.malformed: app-channel packets ignored */
    uint8_t thermal;           /* log beavis.thermal: enum beavis_thermal_state */

    /* What the vehicle does. */
    uint8_t armed;             /* the app's arming, which the glue hands to the firmware's supervisor */
    uint16_t motors[4];        /* what M1..M4 get this tick (PWM, 0..65535) */
    uint8_t stop_override;     /* set once by a shut-down battery: the glue turns motorPowerSet.enable off */

    /* Its own bookkeeping. */
    uint16_t commanded[4];
    float health[4];           /* FaultInject: the share of its thrust each motor keeps */
    uint32_t now_ms, last_command_ms;
    uint8_t pm;
    uint8_t warned_low;
    uint8_t thermal_said;      /* the camera's error last said on the console (said once, until it is well) */
    uint8_t thermal_skipped;   /* whole frames not sent since the last one sent (thermEvery) */
    beavis_packet outbox[BEAVIS_OUTBOX];
    uint8_t outbox_head, outbox_count;
    uint32_t outbox_dropped;
    char console[BEAVIS_CONSOLE_BYTES];
    uint16_t console_len;
    beavis_thermal_out frames; /* the thermal frame being sent, chunk by chunk */
} beavis_core;

void beavis_init(beavis_core *c);

/* One app-channel packet from the station, received at now_ms; anything malformed is counted
 * in `malformed` and otherwise ignored. */
void beavis_receive(beavis_core *c, const uint8_t *data, size_t len, uint32_t now_ms);

/* The app's tick (100 Hz): the watchdog, the battery's safety and the motors' outputs, given the
 * power manager's state; then the next thermal chunks into the outbox. */
void beavis_tick(beavis_core *c, uint32_t now_ms, uint8_t pm_state);

/* The oldest queued packet for the radio (its length, 0 if none), and taking it off the queue:
 * a glue whose radio queue is full peeks again next time. */
size_t beavis_peek(const beavis_core *c, uint8_t out[BEAVIS_MTU]);
void beavis_pop(beavis_core *c);

/* What the camera's last step gave (`whole`: beavis_camera_step's answer): a whole frame to send,
 * or its state, which is logged and, for an error, said once on the console. */
void beavis_thermal_update(beavis_core *c, const beavis_camera *cam, int whole);

/* Bit i: motor i + 1 may run (StatusReply.motor_enable_mask). */
uint8_t beavis_motor_mask(const beavis_core *c);

/* What the app said on the console since the last call (NUL-terminated, then emptied). */
size_t beavis_console_take(beavis_core *c, char *out, size_t size);

#endif
