"""The campaign report: a campaign's distributions drawn as the paper draws them (CDFs of
detection and response times, flight time against duty cycle), the paper's figure marked on each,
beside every figure of the result in a table, as one self-contained HTML page built of
groundstation/core/report_page.py's parts. matplotlib is imported only when a report is drawn: the
command line's start-up and the pure layers never load it."""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from groundstation.core.report_page import (
    OURS,
    PAPER,
    REFERENCE,
    cdf,
    figure,
    mark_paper,
    new_figure,
    page,
    section,
    table,
)
from protocols.json_types import JsonObject


def _p(values: Sequence[float], q: float) -> float | None:
    xs = sorted(values)
    if not xs:
        return None
    k = (len(xs) - 1) * q / 100.0
    lo, hi = math.floor(k), math.ceil(k)
    return xs[lo] + (xs[hi] - xs[lo]) * (k - lo)


# --- the campaigns' figures ---------------------------------------------------------------------
Figures = list[str]


def _faults(r: JsonObject) -> Figures:
    fig, ax = new_figure(7.5, 4.2)
    names = {"beavis": ("ours (beavis)", OURS), "paper": ("the paper's Algorithm 1", REFERENCE)}
    for key, (label, colour) in names.items():
        d = r["detectors"].get(key)
        if d is not None:
            cdf(ax, d.get("detect_times_s", []), d["fault_flights"], f"{label}: p90 {d['detect_p90_s']} s", colour)
    p90 = r.get("paper", {}).get("detect_p90_s")
    if p90 is not None:
        mark_paper(ax, p90, 0.9, f"paper: 90 % within {p90} s")
    ax.set_xlabel("detection time after the motor cut (s)")
    ax.set_xlim(0.0, max(6.0, (p90 or 0.0) * 1.15))
    ax.legend(loc="lower right")
    out = [figure(fig, f"CDF of the rotor-fault detection time, {r['n']} fault flights per detector, wind "
                       f"{r['wind_mps']} m/s (the paper: 90 % within {p90} s)")]
    fig, ax = new_figure(7.5, 3.4)
    bars = [(f"{names[k][0]}", d.get("recovered_fraction"), names[k][1]) for k, d in r["detectors"].items()]
    ref = r.get("four_motor_reference", {}).get("landed_within_0_5_m_fraction")
    bars.append(("four motors, no fault (reference)", ref, "#bdc3c7"))
    labels = [b[0] for b in bars]
    ax.barh(labels, [b[1] or 0.0 for b in bars], color=[b[2] for b in bars])
    for i, b in enumerate(bars):
        ax.text((b[1] or 0.0) + 0.01, i, "-" if b[1] is None else f"{100 * b[1]:.1f} %", va="center")
    ax.set_xlim(0.0, 1.15)
    ax.set_xlabel("share of fault flights recovered (landed within 0.5 m of the recovery point)")
    out.append(figure(fig, "Recovery after the fault, by detector, and the same flights on four motors"))
    return out


def _altitude_step(r: JsonObject) -> Figures:
    fig, ax = new_figure(7.5, 4.2)
    samples = r.get("response_times_s", [])
    cdf(ax, samples, r["n"], f"ours: p50 {r['response_p50_s']} s, p90 {r['response_p90_s']} s", OURS)
    p90 = r.get("paper", {}).get("response_p90_s")
    if p90 is not None:
        mark_paper(ax, p90, 0.9, f"paper: 90 % within {p90} s")
    ax.set_xlabel("time until the separation is back within 0.1 m of 1.75 m (s)")
    ax.set_xlim(0.0, max(3.0, (max(samples) if samples else 0.0) * 1.1, (p90 or 0.0) * 1.3))
    ax.legend(loc="lower right")
    return [figure(fig, f"CDF of the response time to the acrylic sheet (1.75 m cut to 0.75 m), {r['n']} trials, "
                        f"wind {r['wind_mps']} m/s (the paper: 90 % within {p90} s)")]


def _lifetime(r: JsonObject) -> Figures:
    fig, ax = new_figure(7.5, 4.6)
    paper = r.get("paper", {})
    styles = {"heading": ("heading held", OURS, "o"), "free_heading": ("free heading (translation only)",
                                                                      "#17a589", "s")}
    for key, (label, colour, marker) in styles.items():
        caps = sorted(r[key], key=float)
        ax.plot([float(c) for c in caps], [r[key][c] for c in caps], marker=marker, color=colour, linewidth=2,
                label=f"ours, {label}")
        pts = paper.get(key, {})
        ax.plot([float(c) for c in pts], list(pts.values()), marker=marker, markersize=11, linestyle="none",
                markerfacecolor="none", markeredgecolor=PAPER, markeredgewidth=2, label=f"paper, {label}")
    over = paper.get("heading_0_min_over")
    if over is not None:  # (the same for both: the paper says "over two hours" at 0 %)
        ax.annotate(f"paper: over {over} min", (0.0, over), xytext=(8, -4), textcoords="offset points",
                    color=PAPER, fontsize=9)
        ax.plot([0.0], [over], marker="^", color=PAPER, markersize=9, linestyle="none")
    if paper.get("crazyflie_min") is not None:
        ax.axhline(paper["crazyflie_min"], color=PAPER, linestyle="--", label=f"paper: Crazyflie 2.1, "
                   f"{paper['crazyflie_min']} min")
    ax.axhline(r["crazyflie_min"], color=REFERENCE, linestyle=":",
               label=f"ours: Crazyflie 2.1, {r['crazyflie_min']} min")
    ax.set_yscale("log")
    ax.set_xticks([float(c) for c in r["heading"]])
    ax.set_xlabel("motor duty cycle cap (%)")
    ax.set_ylabel("flight time on one 300 mAh battery (min)")
    ax.legend(fontsize=8, loc="upper right")
    return [figure(fig, "Flight time against the motor duty cycle, heading held and free, beside a Crazyflie 2.1 on "
                        "the same battery (hollow: the paper's figures)")]


def _errors_cdf(r: JsonObject) -> Figures:
    fig, ax = new_figure(7.5, 4.0)
    for key, label, colour in (("time_errors", "flight time", OURS), ("energy_errors", "energy", "#e67e22"),
                               ("survey_energy_errors", "energy, surveys", "#8e44ad")):
        samples = [100.0 * e for e in r.get(key, [])]
        cdf(ax, samples, len(samples), f"{label}: p90 {_fmt_pct(_p(samples, 90))}", colour)
    ax.set_xlabel("error of the pre-flight estimate (%)")
    ax.legend(loc="lower right")
    return [figure(fig, f"CDF of the pre-flight estimate's errors over {r['n']} random missions and "
                        f"{r.get('surveys', 0)} surveys of random blocks (the paper has no such estimate: no paper "
                        "figure to mark)")]


def _fmt_pct(v: float | None) -> str:
    return "-" if v is None else f"{v:.1f} %"


def _balloon(r: JsonObject) -> Figures:
    fig, ax = new_figure(7.5, 4.0)
    rows = r["payloads"]
    ax.plot([p["payload_g"] for p in rows], [p["diameter_cm"] for p in rows], marker="o", color=OURS, linewidth=2,
            label="balloon diameter for neutral buoyancy at 10 m")
    ax.axhline(r["takeoff_126g_diameter_cm"], color=PAPER, linestyle="--",
               label=f"Table 1's 126.2 g take-off: {r['takeoff_126g_diameter_cm']} cm")
    ax.set_xlabel("payload (g)")
    ax.set_ylabel("balloon diameter (cm)")
    ax.legend(loc="upper left")
    return [figure(fig, f"Balloon size against payload (the paper's Fig. 3); {r['paper'].get('note', '')}")]


def _fractions(r: JsonObject) -> Figures:
    shares = [(k.removesuffix("_fraction").replace("_", " "), v) for k, v in r.items()
              if k.endswith("_fraction") and isinstance(v, int | float)]
    if not shares:
        return []
    fig, ax = new_figure(7.5, 0.5 + 0.5 * len(shares))
    ax.barh([s[0] for s in shares], [s[1] for s in shares], color=OURS)
    for i, (_, v) in enumerate(shares):
        ax.text(v + 0.01, i, f"{100 * v:.1f} %", va="center")
    ax.set_xlim(0.0, 1.15)
    ax.invert_yaxis()
    ax.set_xlabel("share of fault flights recovered")
    return [figure(fig, "Recovered, by how the three-motor vehicle flies")]


def _tuning(r: JsonObject) -> Figures:
    """The search's curve (each set tried, the best so far) and the held-out figures before and after."""
    curve = r.get("curve", [])
    fig, ax = new_figure(7.5, 3.8)
    xs = range(1, len(curve) + 1)
    ax.scatter(xs, [max(c[0], 0.0) for c in curve], s=12, color=REFERENCE, label="a set tried (false alarms: at 0)")
    ax.step(xs, [c[1] for c in curve], where="post", color=OURS, label="the best so far")
    ax.set_xlabel("trial, in the order it finished")
    ax.set_ylabel("recovered share, training seed")
    ax.set_ylim(max(0.0, min((c[1] for c in curve), default=0.0) - 0.05), 1.01)
    ax.legend(loc="lower right")
    out = [figure(fig, f"The search: {r['trials']} sets of {r['flights_per_trial']} flights each at wind "
                       f"{r['wind_mps']} m/s (seed {r['seed']})")]
    held = r.get("held_out", {})
    pairs = [(k, held[k]) for k in ("built_in", "tuned") if k in held]
    if pairs:
        fig, ax = new_figure(7.5, 2.2)
        ax.barh([k.replace("_", "-") for k, _ in pairs], [h["recovered_fraction"] or 0.0 for _, h in pairs],
                color=[REFERENCE, OURS][:len(pairs)])
        for i, (_, h) in enumerate(pairs):
            ax.text((h["recovered_fraction"] or 0.0) + 0.005, i, f"{h['recovered_fraction']}, "
                    f"{h['false_alarms']} false alarms", va="center", fontsize=9)
        ax.set_xlim(0.8, 1.1)
        ax.set_xlabel("recovered share on the held-out seed")
        out.append(figure(fig, f"Held out: {held['n']} fault trials of seed {held['seed']}, never seen by the search"))
    return out


def against_paper(r: JsonObject) -> Figures:
    """Every scalar figure the paper gives beside ours of the same name, one small plot per figure."""
    pairs = [(k, r[k], v) for k, v in r.get("paper", {}).items()
             if isinstance(v, int | float) and isinstance(r.get(k), int | float)]
    if not pairs:
        return []
    fig, axes = new_figure(7.5, max(2.4, 0.9 + 0.75 * len(pairs)), rows=len(pairs), sharex=False)
    for ax, (key, ours, theirs) in zip(axes if len(pairs) > 1 else [axes], pairs, strict=True):
        ax.barh(["paper", "ours"], [theirs, ours], color=[PAPER, OURS])
        ax.set_title(key, fontsize=9, loc="left")
        ax.set_xlim(0.0, 1.25 * max(theirs, ours, 1e-9))
        for i, v in enumerate((theirs, ours)):
            ax.text(v, i, f" {v:g}", va="center", fontsize=9)
    return [figure(fig, "Ours against the paper's figure of the same name (each in its own unit: the key names it)")]


DRAWN: dict[str, Callable[[JsonObject], Figures]] = {
    "faults": _faults, "altitude-step": _altitude_step, "lifetime": _lifetime, "energy": _errors_cdf,
    "balloon": _balloon, "recovery-bound": _fractions, "tune": _tuning,
}


def flatten(d: JsonObject, prefix: str = "") -> list[tuple[str, Any]]:
    """Every figure of a result as (dotted key, value); a long list of samples as its count."""
    rows: list[tuple[str, Any]] = []
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            rows += flatten(v, key + ".")
        elif isinstance(v, list) and (len(v) > 12 or any(isinstance(x, dict) for x in v)):
            rows.append((key, f"{len(v)} values"))
        else:
            rows.append((key, ", ".join(map(str, v)) if isinstance(v, list) else v))
    return rows


def ours_for(result: JsonObject, key: str) -> Any:
    """Our figure for the paper's `key` (a dotted path): the same path in the result, or in our
    detector's results (the faults campaign)."""
    for root in (result, result.get("detectors", {}).get("beavis", {})):
        node: Any = root
        for part in key.split("."):
            node = node.get(part) if isinstance(node, dict) else None
        if node is not None and not isinstance(node, dict):
            return node
    return None


def campaign_report(result: JsonObject) -> str:
    """The campaign's result (as `beavis-gs campaign NAME --json` prints it) as one HTML page."""
    name = str(result.get("campaign", "campaign"))
    figures = DRAWN.get(name, lambda _r: [])(result)
    if name not in ("lifetime", "balloon"):
        figures += against_paper(result)
    paper = [(k, v, ours_for(result, k)) for k, v in flatten(result.get("paper", {}))]
    sections = [section("Figures", f'<div class="grid">{"".join(figures)}</div>' if figures
                        else "<p>This campaign has no distribution to draw; its figures are in the table below.</p>")]
    if paper:
        sections.append(section("The paper's figures", table(["figure", "paper", "ours"], paper)))
    ours = [(k, v) for k, v in flatten(result) if not k.startswith("paper.")]
    sections.append(section("The result, every figure", table(["figure", "value"], ours)))
    n = result.get("n")
    subtitle = f"beavis-gs campaign {name}" + (f", n = {n}" if n is not None else "") + (
        f", seed {result['seed']}" if "seed" in result else "") + (
        f", {result['wall_s']} s wall" if "wall_s" in result else "")
    return page(f"Campaign {name}", subtitle, sections)


def write_campaign_report(result: JsonObject, path: Path) -> None:
    """Write the report to a new file (FileExistsError if `path` exists: never overwritten; OSError
    if it cannot be written). It is written beside `path` and linked into place, so a reader, or a
    disk that fills, never leaves half a report under its name."""
    text = campaign_report(result)  # drawn first: no empty file left behind if drawing fails
    if path.exists() or path.is_symlink():
        raise FileExistsError(f"{path} exists")
    part = path.with_name(f".{path.name}.{os.getpid()}.part")
    try:
        part.write_text(text, encoding="utf-8")
        os.link(part, path)
    finally:
        part.unlink(missing_ok=True)
