/* crazyflie-firmware src/modules/interface/commander.h */
#pragma once
#include "stabilizer_types.h"
#define COMMANDER_PRIORITY_CRTP 2
void commanderSetSetpoint(setpoint_t *setpoint, int priority);
