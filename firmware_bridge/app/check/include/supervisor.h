/* crazyflie-firmware src/modules/interface/supervisor.h */
#pragma once
#include <stdbool.h>
bool supervisorRequestArming(const bool doArm);
bool supervisorIsArmed();
