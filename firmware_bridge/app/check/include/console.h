/* crazyflie-firmware src/modules/interface/console.h */
#pragma once
int consolePuts(const char *str);
