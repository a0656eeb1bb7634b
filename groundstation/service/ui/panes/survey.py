"""The Survey pane (Fly): while a survey flies and after, its progress (the leg flown of the
route), the frames mapped, the share of the polygons imaged so far, and the roofs the height map
shows with their figures (area, height, mean and maximum temperature, warm share): what the
municipality will read, as it grows; and why the map stopped, when it did. The map itself is draped in the scene."""

from __future__ import annotations

import math

from groundstation.service.ui.cockpit import Cockpit, Now, set_value


class SurveyPane:
    def __init__(self, cockpit: Cockpit) -> None:
        gui = cockpit.gui
        with gui.add_folder("Survey"):
            self.progress = gui.add_progress_bar(0.0, color="orange")
            self.text = gui.add_markdown("no survey flown yet")
            self.roofs = gui.add_markdown("")

    def draw(self, now: Now) -> None:
        s = now.survey
        if s is None:
            return
        m = now.mission
        leg = "" if m is None or m.mission_id != s.mission_id else f"leg {min(m.leg + 1, m.of_legs)} of {m.of_legs} · "
        set_value(self.progress, s.coverage_pct)
        self.text.content = (f"{leg}**{s.frames} frames** mapped · coverage **{s.coverage_pct:.0f} %** of "
                             f"{s.surveyed_m2:.1f} m2 · {len(s.roof_area_m2)} roof(s) found"
                             + (f"  \n**{s.error}**" if s.error else "") + _unflown(s.unflown))
        rows = []
        for k in range(len(s.roof_area_m2)):
            mean, hot = s.roof_mean_c[k], s.roof_max_c[k]
            temps = "not imaged yet" if math.isnan(mean) else f"mean {mean:.1f} °C, max {hot:.1f} °C"
            rows.append(f"roof {k + 1}: {s.roof_area_m2[k]:.2f} m2, {s.roof_height_m[k]:.2f} m high, {temps}, "
                        f"warm {s.roof_warm_share_pct[k]:.1f} %")
        self.roofs.content = "  \n".join(rows)


def _unflown(vehicles: tuple[str, ...]) -> str:
    """A fleet survey's parts left before their end, said under the figures."""
    if not vehicles:
        return ""
    whose = "its part" if len(vehicles) == 1 else "their parts"
    return (f"  \n**{', '.join(vehicles)} left {whose} unflown** (lost, or gone home before the end): mapped as "
            "far as flown, the rest outlined in red")
