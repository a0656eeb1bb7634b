/* The MLX90640 32 x 24 thermal array: its calibration restored from the EEPROM and its object
 * temperatures computed from a RAM read, as the Melexis MLX90640 datasheet, section 11, says.
 *
 * Portable C99, no OS, no I/O, no allocation: the caller reads the words over I2C (16-bit
 * register addresses, 16-bit big-endian words) and hands them in:
 *   - once: MLX90640_EEPROM_WORDS words from MLX90640_EEPROM_ADDR -> mlx90640_restore;
 *   - once: the control register, then writes mlx90640_control_word(it) back;
 *   - per subpage, when the status register's bit 3 (MLX90640_STATUS_NEW_DATA) is set:
 *     MLX90640_RAM_WORDS words from MLX90640_RAM_ADDR, then the status register written with
 *     bit 3 cleared, then mlx90640_subpage with the subpage of status bits 0..2.
 *
 * Pixels are row-major, out[r * 32 + c] for row r 0..23 and column c 0..31: the datasheet's
 * pixel (r + 1, c + 1), number r * 32 + c + 1. In chess mode a pixel belongs to subpage
 * (r + c) % 2, in interleaved mode to r % 2.
 */
#ifndef BEAVIS_MLX90640_H
#define BEAVIS_MLX90640_H

#include <stdint.h>

#define MLX90640_ADDR 0x33          /* 7-bit I2C address (factory default, EEPROM 0x240F) */
#define MLX90640_EEPROM_ADDR 0x2400
#define MLX90640_EEPROM_WORDS 832   /* 0x2400..0x273F */
#define MLX90640_RAM_ADDR 0x0400
#define MLX90640_RAM_WORDS 832      /* 0x0400..0x073F: 768 pixels, then Ta, gain, CP, Vdd words */
#define MLX90640_STATUS_REG 0x8000
#define MLX90640_CONTROL_REG 0x800D
#define MLX90640_ROWS 24
#define MLX90640_COLS 32
#define MLX90640_PIXELS 768

/* Status register 0x8000 (datasheet table "Status register"): bits 0..2 the subpage measured
 * last (0 or 1), bit 3 a new subpage is in RAM (the host clears it by writing it 0), bit 4
 * overwrite enable, bit 5 start a measurement (step mode). */
#define MLX90640_STATUS_SUBPAGE 0x0007u
#define MLX90640_STATUS_NEW_DATA 0x0008u

/* Control register 1 0x800D (datasheet table "Control register 1"): bit 0 subpages mode,
 * bit 2 data hold, bit 3 subpage repeat, bits 4..6 the subpage repeated, bits 7..9 refresh rate
 * (0.5 Hz << n), bits 10..11 ADC resolution (16 + n bits), bit 12 reading pattern (1: chess). */
#define MLX90640_CTRL_SUBPAGES 0x0001u
#define MLX90640_CTRL_DATA_HOLD 0x0004u
#define MLX90640_CTRL_REPEAT 0x0008u
#define MLX90640_CTRL_RATE_SHIFT 7
#define MLX90640_CTRL_RATE_MASK 0x0380u
#define MLX90640_CTRL_RES_SHIFT 10
#define MLX90640_CTRL_RES_MASK 0x0C00u
#define MLX90640_CTRL_CHESS 0x1000u
#define MLX90640_RATE_8HZ 4u        /* a subpage 8 times a second: a whole frame 4 times */
#define MLX90640_RES_19BIT 3u      /* a count is 0.1-0.2 C on the 110-degree part, half of 18 bits' */

/* What mlx90640_subpage assumes of the scene: the emissivity (datasheet 11.2.2.5.4) and the
 * reflected temperature Tr = Ta - MLX90640_TR_SHIFT_C (11.2.2.9: the open-air value). A build
 * may define others (the datasheet's worked example has emissivity 1). */
#ifndef MLX90640_EMISSIVITY
#define MLX90640_EMISSIVITY 0.95f
#endif
#ifndef MLX90640_TR_SHIFT_C
#define MLX90640_TR_SHIFT_C 8.0f
#endif

/* The limits a frame's Ta and Vdd are held to: the datasheet's operating range (-40..85 C) and
 * supply range (3.0..3.6 V), each widened a little for the sensor's own measuring error. */
#define MLX90640_TA_MIN_C (-45.0f)
#define MLX90640_TA_MAX_C 90.0f
#define MLX90640_VDD_MIN_V 2.9f
#define MLX90640_VDD_MAX_V 3.7f

/* The object temperatures a subpage may hold: the datasheet's -40..300 C, widened for its accuracy. */
#define MLX90640_TO_MIN_C (-50.0f)
#define MLX90640_TO_MAX_C 320.0f

#define MLX90640_MAX_DEVIATING 4    /* datasheet, "False pixel correction": at most 4, none adjacent */

/* Return codes: 0 is success. */
#define MLX90640_OK 0
#define MLX90640_ERR_ARG (-1)       /* a NULL pointer, or a subpage other than 0 or 1 */
#define MLX90640_ERR_EEPROM (-2)    /* blank (all 0x0000 / 0xFFFF) or a constant no real part has */
#define MLX90640_ERR_PIXELS (-3)    /* more than 4 deviating pixels, or two of them adjacent */
#define MLX90640_ERR_FRAME (-4)     /* the RAM read: blank, or gain / PTAT words no part gives */
#define MLX90640_ERR_VDD (-5)       /* the measured supply outside MLX90640_VDD_MIN_V..MAX_V */
#define MLX90640_ERR_TA (-6)        /* the measured Ta outside MLX90640_TA_MIN_C..MAX_C */
#define MLX90640_ERR_RESULT (-7)    /* a pixel's temperature came out NaN, infinite or out of range */

/* Everything restored from the EEPROM (datasheet 11.1, "Restoring calibration data from EEPROM",
 * each field from the subsection of its name), in the datasheet's units: counts, volts, degrees
 * Celsius. Index [n] of ks_to, ct and alpha_corr is the datasheet's range n + 1 (11.2.2.9.1). */
typedef struct {
    float kvdd, vdd25;                    /* the Vdd sensor: counts/V, counts */
    float kv_ptat, kt_ptat, v_ptat25, alpha_ptat; /* the Ta sensor */
    float gain_ee;                        /* GAIN */
    float ks_ta;                          /* KsTa, 1/K */
    float tgc;                            /* TGC, the thermal gradient coefficient */
    float ks_to[4];                       /* KsTo1..4, 1/K */
    float ct[4];                          /* corner temperatures -40, 0, CT3, CT4 (C) */
    float alpha_corr[4];                  /* the ranges' sensitivity corrections (11.2.2.9.1) */
    float cp_alpha[2], cp_offset[2];      /* the compensation pixel (CP), subpage 0 and 1 */
    float cp_kta, cp_kv;
    float il_chess[3];                    /* the interleaved/chess corrections C1, C2, C3 */
    float kv[4];                          /* Kv of pixel (r, c) is kv[2 * (r % 2) + c % 2], 1/V */
    float alpha[MLX90640_PIXELS];         /* sensitivity alpha(i,j), counts per K^4 */
    float kta[MLX90640_PIXELS];           /* Kta(i,j), 1/K */
    int16_t offset[MLX90640_PIXELS];      /* offset(i,j), counts */
    uint16_t deviating[MLX90640_MAX_DEVIATING]; /* broken (word 0) or outlier pixels, ascending */
    uint8_t n_deviating;
    uint8_t resolution_ee;                /* the ADC resolution calibrated at (16 + n bits) */
    uint8_t chess_calibrated;             /* 1: calibrated in chess mode (EEPROM 0x240A bit 11 is 0) */
    uint8_t reserved_;
} mlx90640_params;

/* Restore the calibration from the whole EEPROM (0x2400..0x273F). 0, or a negative code (then *p
 * is not to be used). */
int mlx90640_restore(const uint16_t eeprom[MLX90640_EEPROM_WORDS], mlx90640_params *p);

/* One subpage's pixels of `out` (deg C) from a RAM read (832 words at 0x0400), the subpage the
 * status register names and the control register (resolution, chess or interleaved). The other
 * subpage's pixels are left as they are. Deviating pixels are interpolated: the mean of their
 * neighbours (8-neighbourhood) in the same subpage. *ta_c (if not NULL) gets the sensor's Ta.
 * Returns 0, or a negative code: on MLX90640_ERR_RESULT this subpage's pixels are NaN (a frame with
 * one impossible pixel is not trusted), on the others `out` is untouched. */
int mlx90640_subpage(const mlx90640_params *p, const uint16_t ram[MLX90640_RAM_WORDS], int subpage,
                     uint16_t control, float out[MLX90640_PIXELS], float *ta_c);

/* The control register value to write: chess mode, 19-bit ADC, 8 Hz a subpage, both subpages in
 * turn (subpages mode on, repeat and data hold off); the other bits as they are now. */
uint16_t mlx90640_control_word(uint16_t control_now);

#endif
