/* The BEAVIS app's glue to the Crazyflie firmware: its tasks, the app channel, the out-of-tree
 * controller that hands the app's motor outputs to the power distribution in force mode, the
 * supervisor's arming, the power manager, the deck bus's I2C for the MLX90640, and the log and
 * param declarations the station reads. Every decision is the core's (beavis_core.c). */
#include <string.h>

#include "FreeRTOS.h"
#include "app.h"
#include "app_channel.h"
#include "commander.h"
#include "console.h"
#include "controller.h"
#include "i2cdev.h"
#include "log.h"
#include "param.h"
#include "pm.h"
#include "semphr.h"
#include "stabilizer_types.h"
#include "supervisor.h"
#include "task.h"

#include "beavis_core.h"

#define TICK_MS 10u
#define ARMING_WAIT_MS 500u         /* the supervisor has this long to follow an arming request */
#define THERMAL_TASK_STACK 768u     /* words: a frame is encoded on it (772 B); the calibration is static */
#define THERMAL_TASK_PRIORITY 1u    /* below the app's task: a frame may wait, a motor command must not */

static beavis_core core;
static beavis_camera camera;
static SemaphoreHandle_t lock;
static volatile uint16_t motor_out[4]; /* the controller hook's copy: each u16 is written whole */
static paramVarId_t override_enable, critical_voltage;

static uint32_t now_ms(void)
{
    return T2M(xTaskGetTickCount());
}

/* The MLX90640 sends each 16-bit word most significant byte first. */
static int mlx_read(void *ctx, uint16_t reg, uint16_t *words, uint16_t n)
{
    (void)ctx;
    uint8_t *bytes = (uint8_t *)words;
    if (!i2cdevReadReg16(I2C1_DEV, MLX90640_ADDR, reg, (uint16_t)(2u * n), bytes)) {
        return -1;
    }
    for (uint16_t i = 0; i < n; i++) {
        uint8_t hi = bytes[2u * i], lo = bytes[2u * i + 1u];
        words[i] = (uint16_t)((hi << 8) | lo);
    }
    return 0;
}

static int mlx_write(void *ctx, uint16_t reg, uint16_t word)
{
    (void)ctx;
    const uint8_t bytes[2] = {(uint8_t)(word >> 8), (uint8_t)(word & 0xFFu)};
    return i2cdevWriteReg16(I2C1_DEV, MLX90640_ADDR, reg, 2, bytes) ? 0 : -1;
}

/* The power manager's state as pm.state numbers it; the shut-down threshold is its own param. */
static uint8_t pm_state(void)
{
    if (pmGetBatteryVoltage() <= paramGetFloat(critical_voltage)) {
        return BEAVIS_PM_SHUTDOWN;
    }
    return pmIsBatteryLow() ? BEAVIS_PM_LOW : BEAVIS_PM_BATTERY;
}

static void send_queued(void)
{
    uint8_t packet[BEAVIS_MTU];
    size_t n;
    while ((n = beavis_peek(&core, packet)) > 0 && appchannelSendDataPacket(packet, n)) {
        beavis_pop(&core); /* (a full radio queue keeps the rest for the next turn) */
    }
}

/* The supervisor decides whether motors may run: the app asks it to arm as the station asks the
 * app, and follows it when it disarms on its own (a tumble, its pre-flight timeout). */
static void follow_supervisor(uint32_t now)
{
    /* The supervisor locks the vehicle until a reboot once the commander has had no setpoint for
     * 2 s in flight, and a balloon in the air gets no reboot. The app's own watchdog (300 ms) is the
     * one that stops the motors when the station goes quiet; the commander is kept fed meanwhile
     * with a null setpoint, which the controller below does not fly. */
    setpoint_t alive;
    memset(&alive, 0, sizeof(alive));
    commanderSetSetpoint(&alive, COMMANDER_PRIORITY_CRTP);

    static uint8_t requested;
    static uint32_t requested_ms;
    if (core.armed != requested) {
        supervisorRequestArming(core.armed != 0);
        requested = core.armed;
        requested_ms = now;
    } else if (core.armed && !supervisorIsArmed() && now - requested_ms > ARMING_WAIT_MS) {
        core.armed = 0;
        requested = 0;
    }
}

static void tick(void)
{
    uint32_t now = now_ms();
    beavis_tick(&core, now, pm_state());
    follow_supervisor(now);
    for (int i = 0; i < 4; i++) {
        motor_out[i] = core.motors[i];
    }
    if (core.stop_override && paramGetInt(override_enable) != 0) {
        paramSetInt(override_enable, 0); /* (once: a write tells the station, as the emulator's does) */
    }
    char text[BEAVIS_CONSOLE_BYTES];
    if (beavis_console_take(&core, text, sizeof(text)) > 0) {
        consolePuts(text);
    }
    send_queued();
}

/* The camera reads its sensor in a task of its own: a subpage's RAM takes tens of ms on the bus. */
static void thermal_task(void *param)
{
    (void)param;
    const beavis_i2c bus = {mlx_read, mlx_write, NULL};
    beavis_camera_init(&camera, now_ms());
    TickType_t wake = xTaskGetTickCount();
    for (;;) {
        vTaskDelayUntil(&wake, M2T(TICK_MS));
        int whole = beavis_camera_step(&camera, &bus, now_ms());
        xSemaphoreTake(lock, portMAX_DELAY);
        beavis_thermal_update(&core, &camera, whole);
        xSemaphoreGive(lock);
    }
}

void appMain(void)
{
    lock = xSemaphoreCreateMutex();
    beavis_init(&core);
    override_enable = paramGetVarId("motorPowerSet", "enable");
    critical_voltage = paramGetVarId("pm", "criticalLowVoltage"); /* (the deck bus is up since boot) */
    xTaskCreate(thermal_task, "BEAVIS-THERMAL", THERMAL_TASK_STACK, NULL, THERMAL_TASK_PRIORITY, NULL);
    uint8_t packet[APPCHANNEL_MTU];
    TickType_t next = xTaskGetTickCount() + M2T(TICK_MS);
    for (;;) {
        TickType_t now = xTaskGetTickCount();
        int wait_ms = (int32_t)(next - now) > 0 ? (int)T2M(next - now) : 0;
        size_t n = appchannelReceiveDataPacket(packet, sizeof(packet), wait_ms);
        xSemaphoreTake(lock, portMAX_DELAY);
        if (n > 0) {
            beavis_receive(&core, packet, n, now_ms());
            send_queued();
        }
        if ((int32_t)(xTaskGetTickCount() - next) >= 0) {
            next += M2T(TICK_MS);
            tick();
        }
        xSemaphoreGive(lock);
    }
}

/* --- the out-of-tree controller: the app's outputs, as the power distribution's force mode ---- */

void controllerOutOfTreeInit(void)
{
}

bool controllerOutOfTreeTest(void)
{
    return true;
}

void controllerOutOfTree(control_t *control, const setpoint_t *setpoint, const sensorData_t *sensors,
                         const state_t *state, const stabilizerStep_t stabilizerStep)
{
    (void)setpoint;
    (void)sensors;
    (void)state;
    (void)stabilizerStep;
    /* Each motor's share, 0..1, which the power distribution scales by 65535 and truncates; with
     * the battery compensation off (app-config) that is the PWM the station asked for. (Its thrust
     * curve is a stock Crazyflie's, not a sideways propeller's under a balloon: the station's
     * controller closes the loop on the vehicle's own response.) */
    control->controlMode = controlModeForce;
    for (int i = 0; i < STABILIZER_NR_OF_MOTORS; i++) {
        float f = ((float)motor_out[i] + 0.5f) / 65535.0f;
        control->normalizedForces[i] = f < 1.0f ? f : 1.0f;
    }
}

/* --- what the station reads: group `beavis` (the stock firmware logs motor, pm, range, ...) --- */

LOG_GROUP_START(beavis)
LOG_ADD(LOG_UINT16, seq, &core.last_seq)
LOG_ADD(LOG_UINT8, watchdog, &core.watchdog_tripped)
LOG_ADD(LOG_UINT32, malformed, &core.malformed)
LOG_ADD(LOG_UINT8, thermal, &core.thermal)
LOG_GROUP_STOP(beavis)

PARAM_GROUP_START(beavis)
PARAM_ADD(PARAM_UINT16 | PARAM_PERSISTENT, watchdogMs, &core.watchdog_ms)
PARAM_ADD(PARAM_UINT8 | PARAM_PERSISTENT, thermEvery, &core.thermal_every)
PARAM_GROUP_STOP(beavis)
