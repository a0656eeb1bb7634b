/* crazyflie-firmware src/drivers/interface/i2cdev.h (I2cDrv from i2c_drv.h, left incomplete: the glue
 * only takes the deck bus's address). */
#pragma once
#include <stdbool.h>
#include <stdint.h>
typedef struct I2cDrv_s I2cDrv;
typedef I2cDrv I2C_Dev;
extern I2cDrv deckBus;
#define I2C1_DEV &deckBus
bool i2cdevReadReg16(I2C_Dev *dev, uint8_t devAddress, uint16_t memAddress, uint16_t len, uint8_t *data);
bool i2cdevWriteReg16(I2C_Dev *dev, uint8_t devAddress, uint16_t memAddress, uint16_t len, const uint8_t *data);
