/* crazyflie-firmware src/modules/interface/stabilizer_types.h: control_t and control_mode_t as there;
 * the setpoint, sensor and state types only as far as the glue touches them (it passes them on). */
#pragma once
#include <stdint.h>
typedef uint32_t stabilizerStep_t;
typedef struct setpoint_s { uint32_t timestamp; float thrust; } setpoint_t;
typedef struct sensorData_s sensorData_t;
typedef struct state_s state_t;
#define STABILIZER_NR_OF_MOTORS 4
typedef enum control_mode_e {
  controlModeLegacy      = 0,
  controlModeForceTorque = 1,
  controlModeForce       = 2,
} control_mode_t;
typedef struct control_s {
  union {
    struct { int16_t roll; int16_t pitch; int16_t yaw; float thrust; };
    struct { float thrustSi; union { float torque[3]; struct { float torqueX; float torqueY; float torqueZ; }; }; };
    float normalizedForces[STABILIZER_NR_OF_MOTORS]; // 0.0 ... 1.0
  };
  control_mode_t controlMode;
} control_t;
