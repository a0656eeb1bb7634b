/* The check build's declarations of what the glue uses of FreeRTOS, each as the kernel's own
 * (FreeRTOS-Kernel include/FreeRTOS.h, portmacro.h for ARM_CM4F; the firmware's
 * src/config/FreeRTOSConfig.h for M2T/T2M at its 1 kHz tick). Declarations only: nothing is linked. */
#pragma once
#include <stdint.h>
typedef uint32_t TickType_t;
typedef long BaseType_t;
typedef unsigned long UBaseType_t;
#define pdTRUE ((BaseType_t)1)
#define portMAX_DELAY ((TickType_t)0xffffffffUL)
#define M2T(X) ((unsigned int)(X))
#define T2M(X) ((unsigned int)(X))
