/* The MLX90640's arithmetic: calibration from the EEPROM, object temperatures from a subpage.
 *
 * It follows the Melexis datasheet "MLX90640 32x24 IR array" (document 3901090640), section 11
 * "Calculation of the object temperature":
 *   - 11.1, restoring the calibration data from the EEPROM (mlx90640_restore): the Vdd and Ta
 *     sensors, offset, sensitivity alpha, Kta, Kv, GAIN, KsTa, KsTo and the corner temperatures,
 *     the compensation pixel, TGC, the interleaved/chess corrections, the ADC resolution it was
 *     calibrated at, and (Table 10's notes, "False pixel correction") the deviating pixels;
 *   - 11.2.2, the temperature of a pixel (mlx90640_subpage): 11.2.2.1 the resolution correction,
 *     11.2.2.2 Vdd, 11.2.2.3 Ta, 11.2.2.4 the gain, 11.2.2.5 the pixel's gain, offset, Ta and Vdd
 *     compensation, the interleaved-mode correction and the emissivity, 11.2.2.6 the compensation
 *     pixel, 11.2.2.7 the gradient compensation (TGC), 11.2.2.8 the sensitivity (KsTa), 11.2.2.9
 *     To, and 11.2.2.9.1 the object temperature ranges (-40 C, 0 C, CT3, CT4).
 * 11.2.2.9.1's "additional calculation cycle" (needed "to get the best possible accuracy") runs for
 * every pixel: the basic To picks the range, and that range's KsTo, corner temperature and alpha
 * correction give the result (in the basic range: KsTo2, 0 C and 1), as Melexis's reference driver
 * (github melexis/mlx90640-library) does too. Where that driver does a step differently, this
 * follows the datasheet: the emissivity divides before the TGC term is taken off (11.2.2.5.4, then
 * 11.2.2.7), and alpha_comp takes the compensation pixel alpha of the pixel's own pattern, as the
 * worked example's alpha_comp (1.18765e-7) shows (the driver takes the mean of both). Both
 * differences vanish for a part with TGC = 0 (as Melexis's example 110-degree part has) and are
 * hundredths of a degree with TGC = 1 (the worked example's).
 *
 * The Melexis library is not a dependency: it is packaged for none of the three builds of this
 * core (the Crazyflie firmware tree, the STM32 check build, the host's shared library), it calls
 * I2C functions of its own and works on a frame layout of its own, and what it computes is the
 * page of arithmetic below. This file uses nothing but <math.h>: no OS, no I/O, no allocation,
 * float arithmetic (the Cortex-M4's FPU is single precision).
 */
#include "mlx90640.h"

#include <math.h>
#include <stddef.h>

/* EEPROM words (index = address - 0x2400), datasheet Table 10. */
#define EE_CAL_MODE 0x0A        /* bit 11: 0 = calibrated in chess mode */
#define EE_OCC_SCALES 0x10      /* alpha_PTAT, offset scales row / column / remainder */
#define EE_OFFSET_AVG 0x11
#define EE_OCC_ROWS 0x12        /* 6 words of 4 x 4 bits */
#define EE_OCC_COLS 0x18        /* 8 words of 4 x 4 bits */
#define EE_ACC_SCALES 0x20      /* alpha scale - 30, ACC scales row / column / remainder */
#define EE_ALPHA_REF 0x21
#define EE_ACC_ROWS 0x22
#define EE_ACC_COLS 0x28
#define EE_GAIN 0x30
#define EE_PTAT25 0x31
#define EE_KV_KT_PTAT 0x32
#define EE_VDD 0x33
#define EE_KV_RC 0x34
#define EE_IL_CHESS 0x35
#define EE_KTA_RC_CO 0x36
#define EE_KTA_RC_CE 0x37
#define EE_SCALES 0x38          /* resolution, Kv scale, Kta scale 1 - 8, Kta scale 2 */
#define EE_CP_ALPHA 0x39
#define EE_CP_OFFSET 0x3A
#define EE_CP_KV_KTA 0x3B
#define EE_KSTA_TGC 0x3C
#define EE_KSTO_12 0x3D
#define EE_KSTO_34 0x3E
#define EE_CT 0x3F
#define EE_PIXELS 0x40          /* 768 words: offset (15..10), alpha (9..4), Kta (3..1), outlier (0) */

/* RAM words (index = address - 0x0400), datasheet "RAM" map. */
#define RAM_TA_VBE 0x300
#define RAM_CP_SP0 0x308
#define RAM_GAIN 0x30A
#define RAM_TA_PTAT 0x320
#define RAM_CP_SP1 0x328
#define RAM_VDD_PIX 0x32A

#define KELVIN 273.15f

/* Bits `shift`.. of `w`, `bits` wide, unsigned or two's complement. */
static int32_t ubits(uint16_t w, unsigned shift, unsigned bits)
{
    return (int32_t)(((unsigned)w >> shift) & ((1u << bits) - 1u));
}

static int32_t sbits(uint16_t w, unsigned shift, unsigned bits)
{
    int32_t v = ubits(w, shift, bits);
    int32_t half = (int32_t)1 << (bits - 1u);
    return v >= half ? v - 2 * half : v;
}

static float pow2f(int32_t n)
{
    return ldexpf(1.0f, (int)n);
}

static int blank(const uint16_t *w, size_t n)
{
    size_t zeros = 0, ones = 0;
    for (size_t i = 0; i < n; i++) {
        zeros += w[i] == 0x0000u;
        ones += w[i] == 0xFFFFu;
    }
    return zeros == n || ones == n;
}

static int pixel_pattern(int r, int c, int chess)
{
    return chess ? (r + c) & 1 : r & 1;
}

/* --- 11.1: restoring the calibration ----------------------------------------------------- */

static void restore_sensors(const uint16_t *ee, mlx90640_params *p)
{
    p->kvdd = (float)(sbits(ee[EE_VDD], 8, 8) * 32);
    p->vdd25 = (float)((ubits(ee[EE_VDD], 0, 8) - 256) * 32 - 8192);
    p->kv_ptat = (float)sbits(ee[EE_KV_KT_PTAT], 10, 6) / 4096.0f;
    p->kt_ptat = (float)sbits(ee[EE_KV_KT_PTAT], 0, 10) / 8.0f;
    p->v_ptat25 = (float)sbits(ee[EE_PTAT25], 0, 16);
    p->alpha_ptat = (float)ubits(ee[EE_OCC_SCALES], 12, 4) / 4.0f + 8.0f;
    p->gain_ee = (float)sbits(ee[EE_GAIN], 0, 16);
    p->ks_ta = (float)sbits(ee[EE_KSTA_TGC], 8, 8) / 8192.0f;
    p->tgc = (float)sbits(ee[EE_KSTA_TGC], 0, 8) / 32.0f;
    p->resolution_ee = (uint8_t)ubits(ee[EE_SCALES], 12, 2);
    p->chess_calibrated = (uint8_t)(ubits(ee[EE_CAL_MODE], 11, 1) == 0);
    p->il_chess[0] = (float)sbits(ee[EE_IL_CHESS], 0, 6) / 16.0f;
    p->il_chess[1] = (float)sbits(ee[EE_IL_CHESS], 6, 5) / 2.0f;
    p->il_chess[2] = (float)sbits(ee[EE_IL_CHESS], 11, 5) / 8.0f;
}

/* KsTo and the corner temperatures of the four ranges, and each range's alpha correction. */
static void restore_ranges(const uint16_t *ee, mlx90640_params *p)
{
    float scale = pow2f(-(ubits(ee[EE_CT], 0, 4) + 8));
    float step = (float)(ubits(ee[EE_CT], 12, 2) * 10);
    p->ks_to[0] = (float)sbits(ee[EE_KSTO_12], 0, 8) * scale;
    p->ks_to[1] = (float)sbits(ee[EE_KSTO_12], 8, 8) * scale;
    p->ks_to[2] = (float)sbits(ee[EE_KSTO_34], 0, 8) * scale;
    p->ks_to[3] = (float)sbits(ee[EE_KSTO_34], 8, 8) * scale;
    p->ct[0] = -40.0f;
    p->ct[1] = 0.0f;
    p->ct[2] = (float)ubits(ee[EE_CT], 4, 4) * step;
    p->ct[3] = p->ct[2] + (float)ubits(ee[EE_CT], 8, 4) * step;
    p->alpha_corr[0] = 1.0f / (1.0f + p->ks_to[0] * (p->ct[1] - p->ct[0]));
    p->alpha_corr[1] = 1.0f;
    p->alpha_corr[2] = 1.0f + p->ks_to[1] * (p->ct[2] - p->ct[1]);
    p->alpha_corr[3] = p->alpha_corr[2] * (1.0f + p->ks_to[2] * (p->ct[3] - p->ct[2]));
}

static void restore_cp(const uint16_t *ee, mlx90640_params *p)
{
    int32_t alpha_scale = ubits(ee[EE_ACC_SCALES], 12, 4) + 27;
    p->cp_alpha[0] = (float)sbits(ee[EE_CP_ALPHA], 0, 10) * pow2f(-alpha_scale);
    p->cp_alpha[1] = p->cp_alpha[0] * (1.0f + (float)sbits(ee[EE_CP_ALPHA], 10, 6) / 128.0f);
    int32_t off0 = sbits(ee[EE_CP_OFFSET], 0, 10);
    p->cp_offset[0] = (float)off0;
    p->cp_offset[1] = (float)(off0 + sbits(ee[EE_CP_OFFSET], 10, 6));
    p->cp_kta = (float)sbits(ee[EE_CP_KV_KTA], 0, 8) * pow2f(-(ubits(ee[EE_SCALES], 4, 4) + 8));
    p->cp_kv = (float)sbits(ee[EE_CP_KV_KTA], 8, 8) * pow2f(-ubits(ee[EE_SCALES], 8, 4));
}

/* The 4-bit row (24) and column (32) corrections of the offset and alpha tables. */
static int32_t row_nibble(const uint16_t *ee, int base, int r)
{
    return sbits(ee[base + r / 4], 4u * (unsigned)(r % 4), 4);
}

/* offset(i,j), alpha(i,j), Kta(i,j) and the four Kv. 0, or MLX90640_ERR_EEPROM for an offset
 * beyond 16 bits (no real part has one). */
static int restore_pixels(const uint16_t *ee, mlx90640_params *p)
{
    uint16_t occ = ee[EE_OCC_SCALES], acc = ee[EE_ACC_SCALES], sc = ee[EE_SCALES];
    int32_t occ_row = (int32_t)1 << ubits(occ, 8, 4), occ_col = (int32_t)1 << ubits(occ, 4, 4);
    int32_t occ_rem = (int32_t)1 << ubits(occ, 0, 4);
    int32_t acc_row = (int32_t)1 << ubits(acc, 8, 4), acc_col = (int32_t)1 << ubits(acc, 4, 4);
    int32_t acc_rem = (int32_t)1 << ubits(acc, 0, 4);
    float alpha_unit = pow2f(-(ubits(acc, 12, 4) + 30));
    int32_t kta_rem = (int32_t)1 << ubits(sc, 0, 4);
    float kta_unit = pow2f(-(ubits(sc, 4, 4) + 8)), kv_unit = pow2f(-ubits(sc, 8, 4));
    int32_t kta_rc[4] = {sbits(ee[EE_KTA_RC_CO], 8, 8), sbits(ee[EE_KTA_RC_CE], 8, 8),
                         sbits(ee[EE_KTA_RC_CO], 0, 8), sbits(ee[EE_KTA_RC_CE], 0, 8)};
    /* [2 * (r % 2) + c % 2]: the datasheet's odd rows/columns (1-based) are r, c even here */
    p->kv[0] = (float)sbits(ee[EE_KV_RC], 12, 4) * kv_unit;
    p->kv[1] = (float)sbits(ee[EE_KV_RC], 4, 4) * kv_unit;
    p->kv[2] = (float)sbits(ee[EE_KV_RC], 8, 4) * kv_unit;
    p->kv[3] = (float)sbits(ee[EE_KV_RC], 0, 4) * kv_unit;
    int32_t off_avg = sbits(ee[EE_OFFSET_AVG], 0, 16), alpha_ref = ubits(ee[EE_ALPHA_REF], 0, 16);
    for (int i = 0; i < MLX90640_PIXELS; i++) {
        int r = i / MLX90640_COLS, c = i % MLX90640_COLS;
        uint16_t w = ee[EE_PIXELS + i];
        int32_t off = off_avg + row_nibble(ee, EE_OCC_ROWS, r) * occ_row + row_nibble(ee, EE_OCC_COLS, c) * occ_col
                      + sbits(w, 10, 6) * occ_rem;
        if (off < INT16_MIN || off > INT16_MAX) {
            return MLX90640_ERR_EEPROM;
        }
        p->offset[i] = (int16_t)off;
        int32_t a = alpha_ref + row_nibble(ee, EE_ACC_ROWS, r) * acc_row + row_nibble(ee, EE_ACC_COLS, c) * acc_col
                    + sbits(w, 4, 6) * acc_rem;
        p->alpha[i] = (float)a * alpha_unit;
        p->kta[i] = (float)(kta_rc[2 * (r % 2) + c % 2] + sbits(w, 1, 3) * kta_rem) * kta_unit;
    }
    return MLX90640_OK;
}

static int adjacent(int a, int b)
{
    int dr = a / MLX90640_COLS - b / MLX90640_COLS, dc = a % MLX90640_COLS - b % MLX90640_COLS;
    return dr >= -1 && dr <= 1 && dc >= -1 && dc <= 1;
}

/* Broken pixels (word 0x0000) and outliers (bit 0 set): at most 4 of them, no two touching. */
static int find_deviating(const uint16_t *ee, mlx90640_params *p)
{
    p->n_deviating = 0;
    for (int i = 0; i < MLX90640_PIXELS; i++) {
        uint16_t w = ee[EE_PIXELS + i];
        if (w != 0x0000u && (w & 1u) == 0u) {
            continue;
        }
        if (p->n_deviating == MLX90640_MAX_DEVIATING) {
            return MLX90640_ERR_PIXELS;
        }
        for (int k = 0; k < p->n_deviating; k++) {
            if (adjacent(p->deviating[k], i)) {
                return MLX90640_ERR_PIXELS;
            }
        }
        p->deviating[p->n_deviating++] = (uint16_t)i;
    }
    return MLX90640_OK;
}

static int is_deviating(const mlx90640_params *p, int i)
{
    for (int k = 0; k < p->n_deviating; k++) {
        if (p->deviating[k] == i) {
            return 1;
        }
    }
    return 0;
}

static int positive(float x)
{
    return x > 0.0f && isfinite(x);
}

/* What no real part has: each is a division by zero, a sign that inverts the physics, or an
 * empty basic range. (NaN fails every test written `!(x > 0)`.) */
static int check_constants(const mlx90640_params *p)
{
    if (!(p->kvdd < 0.0f) || !positive(p->kt_ptat) || !positive(p->v_ptat25) || !positive(p->gain_ee)
        || !positive(p->ct[2]) || !positive(p->cp_alpha[0]) || !positive(p->cp_alpha[1])) {
        return MLX90640_ERR_EEPROM;
    }
    for (int n = 0; n < 4; n++) {
        if (!positive(p->alpha_corr[n])) {
            return MLX90640_ERR_EEPROM;
        }
    }
    for (int i = 0; i < MLX90640_PIXELS; i++) {
        if (is_deviating(p, i)) {
            continue;
        }
        for (int k = 0; k < 2; k++) {
            if (!positive(p->alpha[i] - p->tgc * p->cp_alpha[k]) || !isfinite(p->kta[i])) {
                return MLX90640_ERR_EEPROM;
            }
        }
    }
    return MLX90640_OK;
}

int mlx90640_restore(const uint16_t eeprom[MLX90640_EEPROM_WORDS], mlx90640_params *p)
{
    if (eeprom == NULL || p == NULL) {
        return MLX90640_ERR_ARG;
    }
    /* The whole EEPROM, or just its calibration words, blank: no part is fitted or it is erased. */
    if (blank(eeprom, MLX90640_EEPROM_WORDS) || blank(eeprom + EE_OCC_SCALES, EE_PIXELS - EE_OCC_SCALES)) {
        return MLX90640_ERR_EEPROM;
    }
    restore_sensors(eeprom, p);
    restore_ranges(eeprom, p);
    restore_cp(eeprom, p);
    p->reserved_ = 0;
    int rc = restore_pixels(eeprom, p);
    if (rc == MLX90640_OK) {
        rc = find_deviating(eeprom, p);
    }
    if (rc == MLX90640_OK) {
        rc = check_constants(p);
    }
    return rc;
}

/* --- 11.2.2: a subpage's temperatures ---------------------------------------------------- */

/* What one frame shares among its pixels. */
typedef struct {
    float vdd_dv, ta, ta_dt;     /* Vdd - 3.3 V, Ta and Ta - 25 C */
    float kgain;                 /* 11.2.2.4 */
    float cp_os[2];              /* 11.2.2.6: the compensation pixels, offset-compensated */
    float ta_r;                  /* 11.2.2.9: Tr^4 - (Tr^4 - Ta^4) / emissivity, K^4 */
    float ks_ta_factor;          /* 1 + KsTa (Ta - 25) */
    int chess, il_correct;       /* reading pattern; the pattern is not the calibrated one */
} frame_values;

static float k4(float celsius)
{
    float k = celsius + KELVIN;
    k *= k;
    return k * k;
}

/* Vdd (11.2.2.2) and Ta (11.2.2.3), with the resolution correction (11.2.2.1). */
static int frame_vdd_ta(const mlx90640_params *p, const uint16_t *ram, uint16_t control, frame_values *f)
{
    int32_t res_reg = ubits(control, MLX90640_CTRL_RES_SHIFT, 2);
    float res_corr = pow2f((int32_t)p->resolution_ee - res_reg);
    float vdd_raw = (float)sbits(ram[RAM_VDD_PIX], 0, 16);
    float vdd = (res_corr * vdd_raw - p->vdd25) / p->kvdd + 3.3f;
    if (!(vdd >= MLX90640_VDD_MIN_V && vdd <= MLX90640_VDD_MAX_V)) {
        return MLX90640_ERR_VDD;
    }
    f->vdd_dv = vdd - 3.3f;
    float ptat = (float)sbits(ram[RAM_TA_PTAT], 0, 16), vbe = (float)sbits(ram[RAM_TA_VBE], 0, 16);
    float denominator = ptat * p->alpha_ptat + vbe;
    if (!(ptat > 0.0f) || !(denominator > 0.0f)) {
        return MLX90640_ERR_FRAME;
    }
    float ptat_art = ptat / denominator * 262144.0f; /* x 2^18 */
    float ta = (ptat_art / (1.0f + p->kv_ptat * f->vdd_dv) - p->v_ptat25) / p->kt_ptat + 25.0f;
    if (!(ta >= MLX90640_TA_MIN_C && ta <= MLX90640_TA_MAX_C)) {
        return MLX90640_ERR_TA;
    }
    f->ta = ta;
    f->ta_dt = ta - 25.0f;
    return MLX90640_OK;
}

static int frame_setup(const mlx90640_params *p, const uint16_t *ram, uint16_t control, frame_values *f)
{
    int rc = frame_vdd_ta(p, ram, control, f);
    if (rc != MLX90640_OK) {
        return rc;
    }
    float gain_raw = (float)sbits(ram[RAM_GAIN], 0, 16);
    if (!(gain_raw > 0.0f)) {
        return MLX90640_ERR_FRAME;
    }
    f->kgain = p->gain_ee / gain_raw;
    f->chess = (control & MLX90640_CTRL_CHESS) != 0u;
    f->il_correct = f->chess != (p->chess_calibrated != 0u);
    float cp_ta_vdd = (1.0f + p->cp_kta * f->ta_dt) * (1.0f + p->cp_kv * f->vdd_dv);
    float cp_off1 = p->cp_offset[1] + (f->il_correct ? p->il_chess[0] : 0.0f);
    f->cp_os[0] = (float)sbits(ram[RAM_CP_SP0], 0, 16) * f->kgain - p->cp_offset[0] * cp_ta_vdd;
    f->cp_os[1] = (float)sbits(ram[RAM_CP_SP1], 0, 16) * f->kgain - cp_off1 * cp_ta_vdd;
    float tr4 = k4(f->ta - MLX90640_TR_SHIFT_C);
    f->ta_r = tr4 - (tr4 - k4(f->ta)) / MLX90640_EMISSIVITY;
    f->ks_ta_factor = 1.0f + p->ks_ta * f->ta_dt;
    return MLX90640_OK;
}

/* The interleaved-mode offset correction of a chess-calibrated part (or the other way round):
 * C3 by the row's pattern, C2 by the column's conversion pattern (0, -1, 0, +1 along c % 4). */
static float il_correction(const mlx90640_params *p, int r, int c)
{
    static const float conversion[4] = {0.0f, -1.0f, 0.0f, 1.0f};
    int il = r & 1;
    return p->il_chess[2] * (float)(2 * il - 1) - p->il_chess[1] * conversion[c & 3] * (float)(1 - 2 * il);
}

static float pixel_celsius(const mlx90640_params *p, const frame_values *f, const uint16_t *ram, int i)
{
    int r = i / MLX90640_COLS, c = i % MLX90640_COLS;
    int pattern = pixel_pattern(r, c, f->chess);
    /* 11.2.2.5: gain, offset with its Ta and Vdd dependence, interleaved correction, emissivity */
    float kv = p->kv[2 * (r & 1) + (c & 1)];
    float pix_os = (float)sbits(ram[i], 0, 16) * f->kgain
                   - (float)p->offset[i] * (1.0f + p->kta[i] * f->ta_dt) * (1.0f + kv * f->vdd_dv);
    if (f->il_correct) {
        pix_os += il_correction(p, r, c);
    }
    /* 11.2.2.7: the gradient compensation, with the compensation pixel of the pixel's pattern */
    float v_ir = pix_os / MLX90640_EMISSIVITY - p->tgc * f->cp_os[pattern];
    /* 11.2.2.8: the sensitivity, normalised */
    float a = (p->alpha[i] - p->tgc * p->cp_alpha[pattern]) * f->ks_ta_factor;
    /* 11.2.2.9: To as the basic range has it; (a^3 V + a^4 TaR) = a^3 (V + a TaR) */
    float ks_to2 = p->ks_to[1];
    float sx = ks_to2 * sqrtf(sqrtf(a * a * a * (v_ir + a * f->ta_r)));
    float to = sqrtf(sqrtf(v_ir / (a * (1.0f - ks_to2 * KELVIN) + sx) + f->ta_r)) - KELVIN;
    /* 11.2.2.9.1: again, with the KsTo, corner and alpha correction of the range that To is in */
    int n = to < p->ct[1] ? 0 : to < p->ct[2] ? 1 : to < p->ct[3] ? 2 : 3;
    float range_alpha = a * p->alpha_corr[n] * (1.0f + p->ks_to[n] * (to - p->ct[n]));
    return sqrtf(sqrtf(v_ir / range_alpha + f->ta_r)) - KELVIN;
}

/* A deviating pixel: the mean of its 8-neighbours of the same subpage (its diagonal neighbours
 * in chess mode, its left and right ones in interleaved mode), none of them deviating too. */
static float interpolate(const mlx90640_params *p, const float *out, int i, int chess)
{
    int r = i / MLX90640_COLS, c = i % MLX90640_COLS, pattern = pixel_pattern(r, c, chess);
    float sum = 0.0f;
    int n = 0;
    for (int rr = r - 1; rr <= r + 1; rr++) {
        for (int cc = c - 1; cc <= c + 1; cc++) {
            int j = rr * MLX90640_COLS + cc;
            if (rr < 0 || rr >= MLX90640_ROWS || cc < 0 || cc >= MLX90640_COLS || j == i
                || pixel_pattern(rr, cc, chess) != pattern || is_deviating(p, j)) {
                continue;
            }
            sum += out[j];
            n++;
        }
    }
    return n > 0 ? sum / (float)n : NAN;
}

/* A temperature the part can have measured: finite, within its object range and a margin for its
 * error (a saturated or corrupted word gives hundreds of degrees off a room at 25 C). */
static int measurable(float t)
{
    return isfinite(t) && t >= MLX90640_TO_MIN_C && t <= MLX90640_TO_MAX_C;
}

int mlx90640_subpage(const mlx90640_params *p, const uint16_t ram[MLX90640_RAM_WORDS], int subpage,
                     uint16_t control, float out[MLX90640_PIXELS], float *ta_c)
{
    if (p == NULL || ram == NULL || out == NULL || (subpage != 0 && subpage != 1)) {
        return MLX90640_ERR_ARG;
    }
    if (blank(ram, MLX90640_RAM_WORDS)) {
        return MLX90640_ERR_FRAME;
    }
    frame_values f;
    int rc = frame_setup(p, ram, control, &f);
    if (rc != MLX90640_OK) {
        return rc;
    }
    if (ta_c != NULL) {
        *ta_c = f.ta;
    }
    int bad = 0;
    for (int i = 0; i < MLX90640_PIXELS; i++) {
        if (pixel_pattern(i / MLX90640_COLS, i % MLX90640_COLS, f.chess) == subpage && !is_deviating(p, i)) {
            out[i] = pixel_celsius(p, &f, ram, i);
            bad |= !measurable(out[i]);
        }
    }
    for (int k = 0; k < p->n_deviating; k++) {
        int i = p->deviating[k];
        if (pixel_pattern(i / MLX90640_COLS, i % MLX90640_COLS, f.chess) == subpage) {
            out[i] = interpolate(p, out, i, f.chess);
            bad |= !measurable(out[i]);
        }
    }
    if (!bad) {
        return MLX90640_OK;
    }
    for (int i = 0; i < MLX90640_PIXELS; i++) {
        if (pixel_pattern(i / MLX90640_COLS, i % MLX90640_COLS, f.chess) == subpage) {
            out[i] = NAN;
        }
    }
    return MLX90640_ERR_RESULT;
}

uint16_t mlx90640_control_word(uint16_t control_now)
{
    unsigned set = MLX90640_CTRL_CHESS | (MLX90640_RES_19BIT << MLX90640_CTRL_RES_SHIFT)
                   | (MLX90640_RATE_8HZ << MLX90640_CTRL_RATE_SHIFT) | MLX90640_CTRL_SUBPAGES;
    unsigned cleared = MLX90640_CTRL_CHESS | MLX90640_CTRL_RES_MASK | MLX90640_CTRL_RATE_MASK | MLX90640_CTRL_REPEAT
                       | MLX90640_CTRL_DATA_HOLD | MLX90640_CTRL_SUBPAGES;
    return (uint16_t)(((unsigned)control_now & ~cleared) | set);
}
