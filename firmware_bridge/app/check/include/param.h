/* crazyflie-firmware src/modules/interface/param.h and param_logic.h: the type constants as there;
 * the group macros make a table the compiler checks (types and addresses) instead of the firmware's
 * linker section; paramVarId_t as param_logic.h has it. */
#pragma once
#include <stdint.h>
#define PARAM_1BYTE 0x00
#define PARAM_2BYTES 0x01
#define PARAM_TYPE_INT (0x00 << 2)
#define PARAM_UNSIGNED (0x01 << 3)
#define PARAM_PERSISTENT (1 << 8)
#define PARAM_UINT8 (PARAM_1BYTE | PARAM_TYPE_INT | PARAM_UNSIGNED)
#define PARAM_UINT16 (PARAM_2BYTES | PARAM_TYPE_INT | PARAM_UNSIGNED)
typedef struct paramVarId_s { uint16_t id; uint16_t index; } __attribute__((packed)) paramVarId_t;
paramVarId_t paramGetVarId(const char* group, const char* name);
float paramGetFloat(paramVarId_t varid);
int paramGetInt(paramVarId_t varid);
void paramSetInt(paramVarId_t varid, int valuei);
struct check_param { const char *name; int type; void *address; };
#define PARAM_GROUP_START(NAME) const struct check_param check_param_##NAME[] = { {#NAME, 0, 0},
#define PARAM_ADD(TYPE, NAME, ADDRESS) {#NAME, (TYPE), (ADDRESS)},
#define PARAM_GROUP_STOP(NAME) };
