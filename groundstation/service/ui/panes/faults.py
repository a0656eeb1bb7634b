"""The Faults pane: each motor's health, the fault-tolerant mode, and each detector's statistics
against its alarm thresholds over the last 30 s (the one acted on and those in shadow), so a
pilot sees how close a gust came to an alarm. A detection raises an alarm that stays until closed."""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
import viser
from viser import uplot

from groundstation.service.ui.cockpit import Cockpit, Now, Series
from protocols.messages import FaultResiduals

RESIDUALS_S = 30.0
RESIDUALS_HZ = 10.0  # as the control loop publishes them
COLOURS = ("#1f77b4", "#2ca02c", "#9467bd", "#8c564b")


def residual_series(rows: Iterable[FaultResiduals]) -> dict[str, Series]:
    """Per detector: its statistics' names and (t, each statistic over its threshold...), t in
    seconds before the newest row. Over its threshold, 1 is the alarm line whatever the unit."""
    rows = list(rows)
    if not rows:
        return {}
    last = rows[-1]
    rows = [r for r in rows if r.names == last.names]  # (a restarted flight process may bring other detectors)
    t = np.array([r.t_ns for r in rows], dtype=float) / 1e9
    t -= t[-1]
    ratios = np.array([np.array(r.values) / np.array(r.thresholds) for r in rows])
    out: dict[str, Series] = {}
    for detector in dict.fromkeys(last.detectors):
        cols = [i for i, d in enumerate(last.detectors) if d == detector]
        out[detector] = (tuple(last.names[i] for i in cols), (t, *(np.ascontiguousarray(ratios[:, i]) for i in cols)))
    return out


class FaultsPane:
    def __init__(self, cockpit: Cockpit) -> None:
        self.gui, self.toasts = cockpit.gui, cockpit.toasts
        self.folder = self.gui.add_folder("Faults")
        with self.folder:
            self.text = self.gui.add_markdown("")
            self.values = self.gui.add_markdown("")
        self.plots: dict[str, viser.GuiUplotHandle] = {}
        self._alarmed: int | None = None

    def draw(self, now: Now) -> None:
        f, residuals, series = now.fault, now.residuals, now.residual_series
        failed = f.motor if f is not None and f.detected else None
        motors = " · ".join(f"M{i} {'**FAILED**' if failed == i else 'ok'}" for i in range(1, 5))
        mode = "fault-tolerant" if f is not None and f.mode == "fault-tolerant" else "normal"
        alarm = f"<span style='color:red'>**■ ROTOR FAULT: motor {failed}**</span>  \n" if failed else ""
        self.text.content = f"{alarm}{motors}  \nmode: **{mode}**" + ("" if f is None else f" · acting: {f.detector}")
        if residuals is not None:
            self.values.content = "  \n".join(
                f"{d}: {n} {v:.3g} / {t:.3g}" + (" **over**" if v > t else "")
                for d, n, v, t in zip(residuals.detectors, residuals.names, residuals.values, residuals.thresholds,
                                      strict=True))
        for detector, (names, data) in series.items():
            self._plot(detector, residuals.active if residuals else "", names).data = (*data, np.ones_like(data[0]))
        if failed is not None and self._alarmed != failed:
            self._alarmed = failed
            self.toasts.say("rotor", f"ROTOR FAULT: motor {failed}",
                            f"confidence {f.confidence:.2f}: flying on the three motors left" if f else "", alarm=True)
        elif failed is None:
            self._alarmed = None

    def _plot(self, detector: str, active: str, names: tuple[str, ...]) -> viser.GuiUplotHandle:
        if detector not in self.plots:
            with self.folder:
                self.gui.add_markdown(f"{detector}{' (acting)' if detector == active else ' (shadow)'}: "
                                      f"each statistic over its threshold, last {RESIDUALS_S:.0f} s")
                stats: list[uplot.Series] = [{"label": n, "stroke": COLOURS[i % len(COLOURS)]}
                                             for i, n in enumerate(names)]
                alarm: uplot.Series = {"label": "alarm", "stroke": "red", "dash": (5.0, 5.0)}
                series: tuple[uplot.Series, ...] = ({"label": "t (s)"}, *stats, alarm)
                zero = np.zeros(1)
                self.plots[detector] = self.gui.add_uplot(tuple(zero for _ in series), series,
                                                          scales={"x": {"time": False}}, aspect=2.0)
        return self.plots[detector]
