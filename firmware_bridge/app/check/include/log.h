/* crazyflie-firmware src/modules/interface/log.h: the type constants as there; the group macros make
 * a table the compiler checks instead of the firmware's linker section. */
#pragma once
#define LOG_UINT8  1
#define LOG_UINT16 2
#define LOG_UINT32 3
struct check_log { const char *name; int type; const void *address; };
#define LOG_GROUP_START(NAME) const struct check_log check_log_##NAME[] = { {#NAME, 0, 0},
#define LOG_ADD(TYPE, NAME, ADDRESS) {#NAME, (TYPE), (ADDRESS)},
#define LOG_GROUP_STOP(NAME) };
