"""The MLX90640 thermal camera as the vehicle's I2C bus sees it: its EEPROM, RAM, status and control
registers, so that the app's C driver (firmware_bridge/app/src/mlx90640.c) reads an emulated camera
exactly as it reads a real one.

The app computes the object temperatures on board from the sensor's raw words, as the Melexis MLX90640
datasheet's section 11 says. That arithmetic (words to degrees) lives only in C; this module holds its
inverse, the sensor's physics: given the scene the camera should report, the raw words that the
datasheet's calculation turns back into it.

- `Calibration`: one part's constants, as the datasheet's section 11.1 restores them from the EEPROM.
  `Calibration.typical` draws a realistic part: an MLX90640BAB (110 x 75 degrees, the D110 the vehicle
  carries) with the constants of the part in Melexis's published example data (its sensitivity, about
  4.5e-8 counts/K^4, is a 110-degree part's), or a BAA (55 x 35 degrees) with those of the datasheet's
  worked example (about 1.2e-7); the per-pixel spread drawn anew.
- `encode_eeprom`: the 832-word EEPROM image whose restore gives that calibration back.
- `Mlx90640`: the part's registers. `measure` puts the next subpage of a scene into its RAM.

Units: degrees Celsius, volts; the sensor's own quantities in its ADC counts.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from typing import Literal

import numpy as np

ROWS, COLS = 24, 32
PIXELS = ROWS * COLS
I2C_ADDR = 0x33
EEPROM_ADDR, EEPROM_WORDS = 0x2400, 832
RAM_ADDR, RAM_WORDS = 0x0400, 832
STATUS_REG, CONTROL_REG, I2C_ADDR_REG = 0x8000, 0x800D, 0x8010
STATUS_NEW_DATA = 0x0008  # status bit 3: a subpage is in RAM (the host clears it by writing it 0)
STATUS_OVERWRITE = 0x0010  # status bit 4: the one other bit the host sets
CONTROL_DEFAULT = 0x1901  # the control register after power-on (EEPROM 0x240C): chess, 18 bit, 2 Hz
CONTROL_CHESS = 0x1000
TR_SHIFT_C = 8.0  # the driver's reflected temperature is Ta - 8 C (the datasheet's open-air value)
OBJECT_RANGE_C = (-40.0, 300.0)  # the datasheet's object temperature range: scenes are clipped to it
KELVIN = 273.15
# RAM words (address - 0x0400) beside the 768 pixels
RAM_TA_VBE, RAM_CP = 0x300, (0x308, 0x328)
RAM_GAIN, RAM_TA_PTAT, RAM_VDD_PIX = 0x30A, 0x320, 0x32A
PTAT_PER_KELVIN = 5.48  # the PTAT word is proportional to the die's absolute temperature (both example parts)
GAIN_DRIFT = 6273 / 6383  # the gain word against GAIN of the EEPROM (the datasheet's worked example)

FloatArray = np.ndarray


def _parity_index() -> np.ndarray:
    """Each pixel's row/column parity class, 2 * (r % 2) + c % 2 (the datasheet's Kta and Kv split)."""
    r, c = np.indices((ROWS, COLS))
    return 2 * (r % 2) + c % 2


def pixel_pattern(chess: bool) -> np.ndarray:
    """The subpage of each pixel: (r + c) % 2 in chess mode, r % 2 in interleaved mode."""
    r, c = np.indices((ROWS, COLS))
    return (r + c) % 2 if chess else r % 2


@dataclass(frozen=True, eq=False)
class Calibration:
    """The constants of one part (datasheet 11.1), in the datasheet's units. `ks_to` and `ct` are the
    four object temperature ranges' (ct: -40, 0, CT3, CT4 in C); Kv is stored by row/column parity only,
    so `kv` holds four values in a 24 x 32 pattern. `broken` and `outliers` are pixel numbers r * 32 + c.
    `emissivity` is what the driver assumes (it is not in the EEPROM; the C driver takes 0.95)."""

    k_vdd: int
    vdd25: int
    kv_ptat: float
    kt_ptat: float
    v_ptat25: int
    alpha_ptat: float
    gain_ee: int
    tgc: float
    ks_ta: float
    ks_to: tuple[float, float, float, float]
    ct: tuple[float, float, float, float]
    resolution_ee: int
    chess_calibrated: bool
    cp_alpha: tuple[float, float]
    cp_offset: tuple[int, int]
    cp_kta: float
    cp_kv: float
    il_chess: tuple[float, float, float]
    offset: FloatArray
    alpha: FloatArray
    kta: FloatArray
    kv: FloatArray
    broken: tuple[int, ...] = ()
    outliers: tuple[int, ...] = ()
    emissivity: float = 0.95

    @classmethod
    def typical(cls, rng: np.random.Generator, wide: bool = True) -> Calibration:
        """A realistic part: its constants those of a real MLX90640BAB (`wide`) or BAA, its per-pixel
        offset, sensitivity (vignetted towards the corners) and Kta drawn from `rng`; every value exactly
        what its EEPROM image (`encode_eeprom`) holds."""
        base = _BAB if wide else _BAA
        for _ in range(20):
            offset, alpha, kta = _pixel_spread(rng, wide)
            raw = replace(base, offset=offset, alpha=alpha, kta=kta)
            snapped = _encode(raw)[1]
            if _same(_encode(snapped)[1], snapped):
                return snapped
        raise RuntimeError("no representable part drawn")  # (never seen: a draw fails one time in hundreds)


def _pixel_spread(rng: np.random.Generator, wide: bool) -> tuple[FloatArray, FloatArray, FloatArray]:
    r, c = np.indices((ROWS, COLS))
    x, y = (c - 15.5) / 15.5, (r - 11.5) / 11.5
    # the offsets: a row profile, the even/odd column difference real parts show, a pixel's own share
    offset = (-55.0 + rng.normal(0.0, 8.0, ROWS)[:, None] + np.where(c % 2 == 1, -4.0, 4.0)
              + rng.normal(0.0, 5.0, COLS)[None, :] + np.clip(rng.normal(0.0, 8.0, (ROWS, COLS)), -25, 25))
    # the sensitivity falls towards the edges, more along the 32 columns (the wider field of view)
    alpha0, kx, ky = (5.3e-8, 0.30, 0.15) if wide else (1.32e-7, 0.12, 0.06)
    alpha = alpha0 * (1.0 - kx * x**2 - ky * y**2) * (1.0 + rng.normal(0.0, 0.01, (ROWS, COLS)))
    kta_class = np.array([0.0072, 0.0068, 0.0065, 0.0063] if wide else [0.0064, 0.0051, 0.0052, 0.0051])
    kta = kta_class[_parity_index()] + np.clip(rng.normal(0.0, 0.0003, (ROWS, COLS)), -0.0008, 0.0008)
    return np.rint(offset), alpha, kta


def _same(a: Calibration, b: Calibration) -> bool:
    return all(np.array_equal(np.asarray(getattr(a, f.name)), np.asarray(getattr(b, f.name))) for f in fields(a))


def _parity_pattern(values: tuple[float, float, float, float]) -> FloatArray:
    return np.asarray(values, dtype=float)[_parity_index()]


_FLAT = np.zeros((ROWS, COLS))
# The constants of the part of Melexis's published example data (a BAB by its sensitivity) and of the
# datasheet's worked example (a BAA): the EEPROM fields of those two images, decoded.
_BAB = Calibration(
    k_vdd=-3200, vdd25=-12544, kv_ptat=9 / 4096, kt_ptat=42.625, v_ptat25=12196, alpha_ptat=9.0, gain_ee=5580,
    tgc=0.0, ks_ta=-20 / 8192, ks_to=(-105 / 2**19,) * 4, ct=(-40.0, 0.0, 300.0, 500.0), resolution_ee=2,
    chess_calibrated=True, cp_alpha=(99 / 2**35, 99 / 2**35 * (1 + 1 / 128)), cp_offset=(-69, -65),
    cp_kta=35 / 8192, cp_kv=6 / 16, il_chess=(0.5, 3.5, 0.0), offset=_FLAT, alpha=_FLAT + 4.5e-8, kta=_FLAT + 0.0067,
    kv=_parity_pattern((7 / 16, 6 / 16, 6 / 16, 6 / 16)),
)
_BAA = Calibration(
    k_vdd=-3168, vdd25=-13056, kv_ptat=22 / 4096, kt_ptat=42.25, v_ptat25=12273, alpha_ptat=9.0, gain_ee=6383,
    tgc=1.0, ks_ta=-16 / 8192, ks_to=(-105 / 2**17,) * 4, ct=(-40.0, 0.0, 160.0, 320.0), resolution_ee=2,
    chess_calibrated=True, cp_alpha=(70 / 2**34, 70 / 2**34 * (1 - 7 / 128)), cp_offset=(-75, -77),
    cp_kta=75 / 16384, cp_kv=0.5, il_chess=(1.25, 3.0, 0.125), offset=_FLAT, alpha=_FLAT + 1.2e-7, kta=_FLAT + 0.0055,
    kv=_parity_pattern((5 / 8, 5 / 8, 4 / 8, 4 / 8)),
)


# --- the EEPROM image (datasheet Table 10 and section 11.1) --------------------------------------------------


def _field(value: float, bits: int, shift: int = 0, signed: bool = True, what: str = "") -> int:
    """An integer stored in `bits` bits at `shift`; ValueError if it does not fit."""
    v = int(round(value))
    lo, hi = (-(1 << (bits - 1)), (1 << (bits - 1)) - 1) if signed else (0, (1 << bits) - 1)
    if not lo <= v <= hi or abs(v - value) > 1e-6 * max(1.0, abs(value)):
        raise ValueError(f"{what or 'a field'} = {value} is not representable in {bits} bits")
    return (v & ((1 << bits) - 1)) << shift


def _largest_scale(peak: float, limit: float, lo: int, hi: int) -> int:
    """The largest s in lo..hi with peak * 2**s <= limit (the finest step that still fits)."""
    s = lo
    while s < hi and peak * 2.0 ** (s + 1) <= limit:
        s += 1
    return s


@dataclass(frozen=True)
class _Grid:
    """A table stored as the datasheet stores offset and alpha: ref + row * 2^rs + col * 2^cs + pix * 2^ps."""

    ref: int
    rows: np.ndarray
    cols: np.ndarray
    pix: np.ndarray
    scales: tuple[int, int, int]

    def values(self, with_pixels: bool = True) -> FloatArray:
        rs, cs, ps = self.scales
        common = self.ref + self.rows[:, None] * 2.0**rs + self.cols[None, :] * 2.0**cs
        return common + self.pix * 2.0**ps if with_pixels else common + 0.0 * self.pix


def _fit_scales(a: FloatArray, rs: int, cs: int, ref_range: tuple[int, int]) -> _Grid | None:
    ref = int(np.rint(a.mean()))
    rows = np.clip(np.rint((a.mean(axis=1) - ref) / 2.0**rs), -8, 7)
    cols = np.clip(np.rint((a - ref - rows[:, None] * 2.0**rs).mean(axis=0) / 2.0**cs), -8, 7)
    res = a - ref - rows[:, None] * 2.0**rs - cols[None, :] * 2.0**cs
    ps = 0
    while ps < 15 and (res.max() / 2.0**ps > 31.5 or res.min() / 2.0**ps < -32.5):
        ps += 1
    if ps > 0:  # put the residuals on the 2^ps grid if they share one (a table read back from an image does)
        counts = np.bincount((np.rint(res).astype(np.int64) % (1 << ps)).ravel())
        shift = int(counts.argmax())
        shift -= (1 << ps) if shift >= (1 << (ps - 1)) else 0
        if -32 <= (res.min() - shift) / 2.0**ps and (res.max() - shift) / 2.0**ps <= 31:
            ref, res = ref + shift, res - shift
    if not ref_range[0] <= ref <= ref_range[1]:
        return None
    pix = np.clip(np.rint(res / 2.0**ps), -32, 31)
    return _Grid(ref, rows.astype(np.int64), cols.astype(np.int64), pix.astype(np.int64), (rs, cs, ps))


def _fit_grid(a: FloatArray, ref_range: tuple[int, int]) -> _Grid:
    """The scales and nibbles that hold `a` best (exactly, when it can be held exactly)."""
    best: tuple[float, int, _Grid] | None = None
    for rs in range(16):
        for cs in range(16):
            g = _fit_scales(a, rs, cs, ref_range)
            if g is not None:
                key = (float(np.max(np.abs(g.values() - a))), g.scales[2])
                if best is None or key < best[:2]:
                    best = (key[0], key[1], g)
    if best is None:
        raise ValueError("the table cannot be stored")
    return best[2]


def _nibble_words(values: np.ndarray) -> list[int]:
    """4-bit signed values, four to a word, the first in the lowest bits."""
    return [sum(_field(v, 4, 4 * k, what="a row/column nibble") for k, v in enumerate(values[i:i + 4]))
            for i in range(0, len(values), 4)]


def _encode_kta(cal: Calibration) -> tuple[int, int, np.ndarray, np.ndarray, FloatArray]:
    """Kta scale 1 and 2, the four parity references, the pixels' 3-bit fields, and the values they give."""
    s1 = _largest_scale(max(float(np.abs(cal.kta).max()), abs(cal.cp_kta)), 127.0, 8, 23)
    k = cal.kta * 2.0**s1
    par = _parity_index()
    rc = np.array([np.rint(k[par == i].mean()) for i in range(4)])
    res = k - rc[par]
    s2 = 0
    while s2 < 15 and (res.max() / 2.0**s2 > 3.5 or res.min() / 2.0**s2 < -4.5):
        s2 += 1
    if s2 > 0:  # the residuals of each class onto the 2^s2 grid, as _fit_scales does
        for i in range(4):
            cls = np.rint(res[par == i]).astype(np.int64) % (1 << s2)
            shift = int(np.bincount(cls).argmax())
            shift -= (1 << s2) if shift >= (1 << (s2 - 1)) else 0
            rc[i] += shift
        res = k - rc[par]
    pix = np.clip(np.rint(res / 2.0**s2), -4, 3).astype(np.int64)
    return s1, s2, rc.astype(np.int64), pix, (rc[par] + pix * 2.0**s2) / 2.0**s1


def _corner_word(ct: tuple[float, float, float, float], ks_to_scale: int) -> int:
    for step_code in (1, 2, 3):
        step = 10 * step_code
        n3, n4 = ct[2] / step, (ct[3] - ct[2]) / step
        if n3 == int(n3) and n4 == int(n4) and 1 <= n3 <= 15 and 0 <= n4 <= 15:
            return (step_code << 12) | (int(n4) << 8) | (int(n3) << 4) | (ks_to_scale - 8)
    raise ValueError(f"the corner temperatures {ct} are not representable")


def _sensor_words(cal: Calibration, ee: np.ndarray) -> None:
    """The Vdd and Ta sensors, GAIN, KsTa, TGC, KsTo and the corner temperatures, the corrections."""
    ee[0x31] = _field(cal.v_ptat25, 16, signed=False, what="vPTAT25")
    ee[0x32] = _field(cal.kv_ptat * 4096, 6, 10, what="KvPTAT") | _field(cal.kt_ptat * 8, 10, what="KtPTAT")
    ee[0x33] = (_field(cal.k_vdd / 32, 8, 8, what="kVdd")
                | _field((cal.vdd25 + 8192) / 32 + 256, 8, signed=False, what="Vdd25"))
    ee[0x30] = _field(cal.gain_ee, 16, what="GAIN")
    ee[0x3C] = _field(cal.ks_ta * 8192, 8, 8, what="KsTa") | _field(cal.tgc * 32, 8, what="TGC")
    s = _largest_scale(max(abs(k) for k in cal.ks_to), 127.0, 8, 23)
    ee[0x3D] = _field(cal.ks_to[0] * 2**s, 8, what="KsTo1") | _field(cal.ks_to[1] * 2**s, 8, 8, what="KsTo2")
    ee[0x3E] = _field(cal.ks_to[2] * 2**s, 8, what="KsTo3") | _field(cal.ks_to[3] * 2**s, 8, 8, what="KsTo4")
    ee[0x3F] = _corner_word(cal.ct, s)
    c1, c2, c3 = cal.il_chess
    ee[0x35] = _field(c1 * 16, 6, what="IL C1") | _field(c2 * 2, 5, 6, what="IL C2") | _field(c3 * 8, 5, 11, what="C3")
    ee[0x0A] = 0x0000 if cal.chess_calibrated else 0x0800
    ee[0x0C] = CONTROL_DEFAULT
    ee[0x0F] = I2C_ADDR


def _kv_words(cal: Calibration, ee: np.ndarray) -> tuple[int, FloatArray, float]:
    """Kv by parity class (the mean of each class: the EEPROM keeps no more), and the CP's Kv."""
    par = _parity_index()
    kv = np.array([cal.kv[par == i].mean() for i in range(4)])
    s = _largest_scale(max(float(np.abs(kv).max()) * 127 / 7, abs(cal.cp_kv)), 127.0, 0, 15)
    q = np.rint(kv * 2**s)
    ee[0x34] = (_field(q[0], 4, 12, what="Kv") | _field(q[2], 4, 8, what="Kv") | _field(q[1], 4, 4, what="Kv")
                | _field(q[3], 4, what="Kv"))
    cp_kv = float(np.rint(cal.cp_kv * 2**s))
    return s, (q / 2**s)[par], cp_kv / 2**s


def _encode(cal: Calibration) -> tuple[np.ndarray, Calibration]:
    """The EEPROM image, and the calibration it holds (`cal` itself, or as near as the fields allow)."""
    ee = np.zeros(EEPROM_WORDS, dtype=np.int64)
    _sensor_words(cal, ee)
    alpha_scale = _largest_scale(float(cal.alpha.max()), 32767.0, 30, 45)
    off = _fit_grid(np.asarray(cal.offset, dtype=float), (-32768, 32767))
    alp = _fit_grid(cal.alpha * 2.0**alpha_scale, (0, 65535))
    ee[0x10] = (_field((cal.alpha_ptat - 8) * 4, 4, 12, signed=False, what="alphaPTAT") | (off.scales[0] << 8)
                | (off.scales[1] << 4) | off.scales[2])
    ee[0x11] = _field(off.ref, 16, what="offset average")
    ee[0x12:0x18], ee[0x18:0x20] = _nibble_words(off.rows), _nibble_words(off.cols)
    ee[0x20] = ((alpha_scale - 30) << 12) | (alp.scales[0] << 8) | (alp.scales[1] << 4) | alp.scales[2]
    ee[0x21] = alp.ref
    ee[0x22:0x28], ee[0x28:0x30] = _nibble_words(alp.rows), _nibble_words(alp.cols)
    s1, s2, kta_rc, kta_pix, kta = _encode_kta(cal)
    kv_scale, kv, cp_kv = _kv_words(cal, ee)
    ee[0x36] = _field(kta_rc[0], 8, 8, what="Kta") | _field(kta_rc[2], 8, what="Kta")
    ee[0x37] = _field(kta_rc[1], 8, 8, what="Kta") | _field(kta_rc[3], 8, what="Kta")
    ee[0x38] = (cal.resolution_ee << 12) | (kv_scale << 8) | ((s1 - 8) << 4) | s2
    cp_alpha, cp_kta = _cp_words(cal, ee, alpha_scale - 3, s1, kv_scale)
    words, offset, alpha = _pixel_words(cal, off, alp, kta_pix)
    ee[0x40:] = words
    kta.ravel()[list(cal.broken)] = (kta_rc[_parity_index()] / 2.0**s1).ravel()[list(cal.broken)]
    rep = replace(cal, offset=offset, alpha=alpha / 2.0**alpha_scale, kta=kta, kv=kv, cp_kv=cp_kv,
                  cp_alpha=cp_alpha, cp_kta=cp_kta)
    return ee.astype(np.uint16), rep


def _cp_words(cal: Calibration, ee: np.ndarray, cp_scale: int, kta_scale: int,
              kv_scale: int) -> tuple[tuple[float, float], float]:
    a0 = _field(round(cal.cp_alpha[0] * 2.0**cp_scale), 10, what="CP alpha")
    ratio = (cal.cp_alpha[1] / cal.cp_alpha[0] - 1.0) * 128
    ee[0x39] = _field(round(ratio), 6, 10, what="CP alpha ratio") | a0
    ee[0x3A] = (_field(cal.cp_offset[0], 10, what="CP offset")
                | _field(cal.cp_offset[1] - cal.cp_offset[0], 6, 10, what="CP offset delta"))
    kta = round(cal.cp_kta * 2**kta_scale)
    ee[0x3B] = _field(round(cal.cp_kv * 2**kv_scale), 8, 8, what="CP Kv") | _field(kta, 8, what="CP Kta")
    alpha0 = (a0 - 1024 if a0 >= 512 else a0) / 2.0**cp_scale
    return (alpha0, alpha0 * (1 + round(ratio) / 128)), kta / 2**kta_scale


def _pixel_words(cal: Calibration, off: _Grid, alp: _Grid,
                 kta_pix: np.ndarray) -> tuple[np.ndarray, FloatArray, FloatArray]:
    """The 768 pixel words, and the offset and alpha tables they give. A good pixel whose three fields
    are all 0 would read as broken (word 0x0000): its offset field moves one step."""
    off_pix = off.pix.copy()
    flag = np.zeros((ROWS, COLS), dtype=np.int64)
    flag.ravel()[list(cal.outliers)] = 1
    zero = (off_pix == 0) & (alp.pix == 0) & (kta_pix == 0) & (flag == 0)
    off_pix[zero] = 1
    words = ((off_pix & 0x3F) << 10) | ((alp.pix & 0x3F) << 4) | ((kta_pix & 0x7) << 1) | flag
    offset = replace(off, pix=off_pix).values()
    alpha = alp.values()
    broken = list(cal.broken)
    words.ravel()[broken] = 0
    offset.ravel()[broken] = off.values(with_pixels=False).ravel()[broken]
    alpha.ravel()[broken] = alp.values(with_pixels=False).ravel()[broken]
    return words.ravel(), offset, alpha


def encode_eeprom(cal: Calibration) -> np.ndarray:
    """The part's EEPROM (832 words from 0x2400) from which the datasheet's restore gives `cal` back: the
    scale fields are chosen for the finest step that holds each table. ValueError if a constant cannot be
    stored at all."""
    return _encode(cal)[0]


# --- the physics: the words a scene gives (the inverse of the datasheet's section 11.2) ----------------------


def _int16_words(values: FloatArray) -> np.ndarray:
    """Signed counts as the part's 16-bit words (saturated, as its ADC is)."""
    counts = np.clip(np.rint(np.nan_to_num(values, nan=0.0)), -32768, 32767)
    return counts.astype(np.int64).astype(np.uint16)


@dataclass(frozen=True)
class _Frame:
    """What one subpage's measurement shares among its pixels, as the driver will see it."""

    ta_c: float
    dta: float
    dv: float
    kgain: float
    cp_os: tuple[float, float]
    il_correct: bool


def _aux_words(cal: Calibration, ta_c: float, vdd_v: float, resolution: int,
               il_correct: bool) -> tuple[dict[int, int], _Frame]:
    """The Ta (PTAT, VBE), gain, Vdd and compensation pixel words; the CPs see no thermal gradient."""
    dv = vdd_v - 3.3
    scale = 2.0 ** (resolution - cal.resolution_ee)
    ptat_art = ((ta_c - 25.0) * cal.kt_ptat + cal.v_ptat25) * (1.0 + cal.kv_ptat * dv)
    # of the PTAT words within two counts of the physical value, the one whose VBE comes nearest a whole
    # count (so that rounding VBE moves Ta by a thousandth of a degree at most)
    candidates = round(PTAT_PER_KELVIN * (ta_c + KELVIN)) + np.arange(-2, 3)
    vbes = candidates * (2.0**18 / ptat_art - cal.alpha_ptat)
    best = int(np.argmin(np.abs(vbes - np.rint(vbes))))
    ptat, vbe = float(candidates[best]), float(vbes[best])
    gain = float(np.clip(round(cal.gain_ee * scale * GAIN_DRIFT), 1, 32767))
    kgain = cal.gain_ee / gain
    cp_factor = (1.0 + cal.cp_kta * (ta_c - 25.0)) * (1.0 + cal.cp_kv * dv)
    cp_off = (cal.cp_offset[0], cal.cp_offset[1] + (cal.il_chess[0] if il_correct else 0.0))
    cp_raw = [float(np.clip(round(o * cp_factor / kgain), -32768, 32767)) for o in cp_off]
    cp_os = (cp_raw[0] * kgain - cp_off[0] * cp_factor, cp_raw[1] * kgain - cp_off[1] * cp_factor)
    words = {RAM_TA_VBE: vbe, RAM_TA_PTAT: ptat, RAM_GAIN: gain, RAM_CP[0]: cp_raw[0], RAM_CP[1]: cp_raw[1],
             RAM_VDD_PIX: (cal.vdd25 + cal.k_vdd * dv) * scale}
    frame = _Frame(ta_c, ta_c - 25.0, dv, kgain, cp_os, il_correct)
    return {k: int(_int16_words(np.array(v))) for k, v in words.items()}, frame


def _basic_to(v: FloatArray, a: FloatArray, ta_r: float, ks_to2: float) -> FloatArray:
    """The datasheet's first To (11.2.2.9), the one that picks the range of the second."""
    sx = ks_to2 * a * np.maximum(v / a + ta_r, 0.0) ** 0.25
    return np.maximum(v / (a * (1.0 - ks_to2 * KELVIN) + sx) + ta_r, 0.0) ** 0.25 - KELVIN


def _ir_signal(cal: Calibration, to_c: FloatArray, a: FloatArray, ta_r: float) -> FloatArray:
    """The compensated IR signal V_IR for which the driver computes `to_c` (C) at sensitivity `a`.

    The driver's second pass (11.2.2.9.1) is To = (V / (a corr_n (1 + KsTo_n (To1 - CT_n))) + TaR)^(1/4),
    n the range of the first pass's To1(V): solved for V by fixed-point iteration, each step taking the
    range as the driver would. (The map is continuous across the corners and contracts by |KsTo| X / 4To^3,
    a few hundredths: ten steps leave nothing.)"""
    x = (to_c + KELVIN) ** 4 - ta_r
    ks, corr, ct = np.asarray(cal.ks_to), _alpha_corr(cal), np.asarray(cal.ct)
    to1 = to_c
    for _ in range(10):
        n = np.digitize(to1, ct[1:])  # 0 below 0 C, 1 in 0 C .. CT3, 2 in CT3 .. CT4, 3 above
        v = x * a * corr[n] * (1.0 + ks[n] * (to1 - ct[n]))
        to1 = _basic_to(v, a, ta_r, cal.ks_to[1])
    return v


def _alpha_corr(cal: Calibration) -> FloatArray:
    k, ct = cal.ks_to, cal.ct
    c3 = 1.0 + k[1] * (ct[2] - ct[1])
    return np.array([1.0 / (1.0 + k[0] * (ct[1] - ct[0])), 1.0, c3, c3 * (1.0 + k[2] * (ct[3] - ct[2]))])


def _il_correction(cal: Calibration) -> FloatArray:
    """The offset correction the driver adds in the other reading pattern than the calibrated one."""
    r, c = np.indices((ROWS, COLS))
    il = r % 2
    conversion = np.array([0.0, -1.0, 0.0, 1.0])[c % 4] * (1 - 2 * il)
    return cal.il_chess[2] * (2 * il - 1) - cal.il_chess[1] * conversion


def _pixel_words_for(cal: Calibration, celsius: FloatArray, f: _Frame, pattern: np.ndarray) -> np.ndarray:
    """The raw pixel words (all 768) for a scene: the driver's chain run backwards."""
    tr4 = (f.ta_c - TR_SHIFT_C + KELVIN) ** 4
    ta_r = tr4 - (tr4 - (f.ta_c + KELVIN) ** 4) / cal.emissivity
    cp_alpha, cp_os = np.asarray(cal.cp_alpha)[pattern], np.asarray(f.cp_os)[pattern]
    a = (cal.alpha - cal.tgc * cp_alpha) * (1.0 + cal.ks_ta * f.dta)
    to_c = np.clip(celsius, *OBJECT_RANGE_C)
    pix_os = (_ir_signal(cal, to_c, a, ta_r) + cal.tgc * cp_os) * cal.emissivity
    if f.il_correct:
        pix_os = pix_os - _il_correction(cal)
    pix_gain = pix_os + cal.offset * (1.0 + cal.kta * f.dta) * (1.0 + cal.kv * f.dv)
    words = _int16_words(pix_gain / f.kgain)
    words.ravel()[list(cal.broken)] = 0  # a dead pixel (the driver never reads it)
    return words


class Mlx90640:
    """The part's registers, 16-bit words at 16-bit addresses: EEPROM 0x2400..0x273F, RAM 0x0400..0x073F,
    status 0x8000, control 0x800D, I2C address 0x8010. Any other address (the ROM at 0x0000..0x03FF too)
    reads 0 and ignores writes, as the part's unused space does: a driver reading the wrong place sees a
    blank EEPROM or RAM, which its checks refuse. The EEPROM and RAM are read-only to the host here.
    `measure` is the part finishing its next subpage; `subpage_period_s` says how often that is.

    Faults, for tests: `break_eeprom` (its EEPROM reads garbage), `freeze` (it stops measuring: no new
    data, or the same RAM flagged new again), `present = False` (unplugged: nothing acknowledges its
    address, the bus error the driver sees, OSError here)."""

    def __init__(self, cal: Calibration, rng: np.random.Generator) -> None:
        self.rng = rng
        words, self.calibration = _encode(cal)
        self.eeprom = words
        self.ram = np.zeros(RAM_WORDS, dtype=np.uint16)
        self.status = 0x0000
        self.control = int(words[0x0C])
        self.present = True
        self.frozen: Literal["no", "hang", "repeat"] = "no"
        self.subpages_measured = 0
        self._next = 0

    def read(self, reg: int, n: int) -> np.ndarray:
        """`n` words from consecutive registers starting at `reg`."""
        if n < 1 or not 0 <= reg <= 0xFFFF - (n - 1):
            raise ValueError(f"cannot read {n} words at 0x{reg:04X}")
        if not self.present:
            raise OSError("the MLX90640 does not acknowledge its address")
        out = np.zeros(n, dtype=np.uint16)
        regions: tuple[tuple[int, np.ndarray | list[int]], ...] = (
            (EEPROM_ADDR, self.eeprom), (RAM_ADDR, self.ram), (STATUS_REG, [self.status]),
            (CONTROL_REG, [self.control]), (I2C_ADDR_REG, [int(self.eeprom[0x0F])]))
        for start, data in regions:
            lo, hi = max(reg, start), min(reg + n, start + len(data))
            if lo < hi:
                out[lo - reg:hi - reg] = np.asarray(data, dtype=np.uint16)[lo - start:hi - start]
        return out

    def write(self, reg: int, word: int) -> None:
        """The control register takes any word; of the status register, bit 3 is cleared by writing it 0
        and bit 4 is set as written (bits 0..2 are the part's)."""
        if not 0 <= word <= 0xFFFF:
            raise ValueError(f"not a 16-bit word: {word}")
        if not self.present:
            raise OSError("the MLX90640 does not acknowledge its address")
        if reg == CONTROL_REG:
            self.control = word
        elif reg == STATUS_REG:
            self.status = (self.status & 0x0007) | (word & STATUS_OVERWRITE) | (self.status & word & STATUS_NEW_DATA)

    def measure(self, celsius: FloatArray, ta_c: float = 25.0, vdd_v: float = 3.3) -> None:
        """The next subpage of the scene `celsius` (24 x 32, C, as the driver is to compute it: emissivity
        and reflected temperature as it assumes), with the die at `ta_c` and the supply at `vdd_v`. Its
        pixels get the words the datasheet's calculation turns back into `celsius`, exactly but for half an
        ADC step (the words are whole counts), in every object temperature range; the scene is clipped to
        the datasheet's -40..300 C."""
        scene = np.asarray(celsius, dtype=float)
        if scene.shape != (ROWS, COLS) or not np.isfinite(scene).all():
            raise ValueError("a scene is 24 x 32 finite temperatures")
        if self.frozen == "hang":
            return
        subpage = self._subpage()
        if self.frozen == "no":
            self._fill(scene, ta_c, vdd_v, subpage)
        self.status = (self.status & ~0x0007 & 0xFFFF) | subpage | STATUS_NEW_DATA
        self.subpages_measured += 1

    @property
    def subpage_period_s(self) -> float:
        """How often the part finishes a subpage at the control register's refresh rate (bits 7..9:
        0.5 Hz x 2^n): how often the emulator is to call `measure`."""
        return 2.0 / 2 ** ((self.control >> 7) & 0x7)

    def _subpage(self) -> int:
        """Control bit 0 off: subpage 0 only; bit 3 on: the subpage of bits 4..6; else 0, 1, 0, 1..."""
        if not self.control & 0x0001:
            return 0
        if self.control & 0x0008:
            return (self.control >> 4) & 1
        subpage, self._next = self._next, 1 - self._next
        return subpage

    def _fill(self, scene: FloatArray, ta_c: float, vdd_v: float, subpage: int) -> None:
        cal = self.calibration
        chess = bool(self.control & CONTROL_CHESS)
        resolution = (self.control >> 10) & 0x3
        aux, frame = _aux_words(cal, ta_c, vdd_v, resolution, chess != cal.chess_calibrated)
        pattern = pixel_pattern(chess)
        words = _pixel_words_for(cal, scene, frame, pattern)
        pixels = self.ram[:PIXELS].reshape(ROWS, COLS)
        pixels[pattern == subpage] = words[pattern == subpage]
        # the part's other internal readings, which differ from one subpage to the next (the driver reads
        # none of them): a real part's RAM is never the same twice, a stuck one's is
        self.ram[PIXELS:] = self.rng.integers(-4, 5, RAM_WORDS - PIXELS).astype(np.int16).astype(np.uint16)
        for k, w in aux.items():
            self.ram[k] = w

    def break_eeprom(self, kind: Literal["zeros", "ones", "random"] = "random") -> None:
        """From now on the EEPROM reads all 0x0000, all 0xFFFF, or random words."""
        if kind == "random":
            self.eeprom = self.rng.integers(0, 0x10000, EEPROM_WORDS).astype(np.uint16)
        else:
            self.eeprom = np.full(EEPROM_WORDS, 0 if kind == "zeros" else 0xFFFF, dtype=np.uint16)

    def freeze(self, repeat: bool = False) -> None:
        """The part stops measuring: `measure` changes nothing more (its status never says new data again),
        or with `repeat` flags new data again (the subpage number going on) over the same stale RAM."""
        self.frozen = "repeat" if repeat else "hang"

    def thaw(self) -> None:
        self.frozen = "no"
