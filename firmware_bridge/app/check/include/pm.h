/* crazyflie-firmware src/hal/interface/pm.h */
#pragma once
#include <stdbool.h>
float pmGetBatteryVoltage(void);
bool pmIsBatteryLow(void);
