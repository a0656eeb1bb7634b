"""The Flight pane: the numbers a pilot reads in flight in one block (height, separation from
what lies below, speed, heading, the next waypoint's distance and ETA) and a heading indicator,
seen from above as the top-down camera shows the room (+x to the right, +y up)."""

from __future__ import annotations

import math

from groundstation.service.ui.cockpit import Cockpit, Now

DIAL_PX = 96


def heading_dial(yaw_deg: float | None) -> str:
    """An SVG dial with the vehicle's heading as an arrow (none before the first pose)."""
    r = DIAL_PX / 2
    ticks = "".join(f"<text x='{r + (r - 9) * math.cos(math.radians(a)):.1f}' "
                    f"y='{r - (r - 9) * math.sin(math.radians(a)) + 4:.1f}' text-anchor='middle' "
                    f"font-size='10' fill='#555'>{label}</text>"
                    for a, label in ((0, "+x"), (90, "+y"), (180, "−x"), (270, "−y")))
    arrow = "" if yaw_deg is None else (
        f"<g transform='rotate({-yaw_deg:.1f} {r} {r})'><line x1='{r}' y1='{r}' x2='{r + r - 18}' y2='{r}' "
        f"stroke='#f0b400' stroke-width='4'/><polygon points='{2 * r - 12},{r} {2 * r - 22},{r - 6} "
        f"{2 * r - 22},{r + 6}' fill='#f0b400'/></g>")
    return (f"<svg width='{DIAL_PX}' height='{DIAL_PX}' viewBox='0 0 {DIAL_PX} {DIAL_PX}' role='img' "
            f"aria-label='heading'><circle cx='{r}' cy='{r}' r='{r - 1}' fill='#f4f4f6' stroke='#999'/>"
            f"{ticks}{arrow}<circle cx='{r}' cy='{r}' r='3' fill='#333'/></svg>")


def numbers(now: Now) -> str:
    """The block's lines, in SI units."""
    fs, m = now.flight, now.mission
    if fs is None:
        return "no pose yet"
    speed = math.hypot(fs.vx, fs.vy)
    lines = [f"height **{fs.z:.2f} m** · separation **{fs.sep:.2f} m**",
             f"speed **{speed:.2f} m/s** · climb **{fs.vz:+.2f} m/s**",
             f"heading **{math.degrees(fs.yaw):.0f}°**"]
    if m is not None and m.mission_id is not None and m.leg < m.of_legs:
        distance = "" if m.distance_m is None else f" · **{m.distance_m:.2f} m**"
        eta = "" if m.eta_s is None else f" · ETA **{m.eta_s:.0f} s**"
        lines.append(f"to waypoint {m.leg + 1} of {m.of_legs}{distance}{eta}")
    return "  \n".join(lines)


class FlightPane:
    def __init__(self, cockpit: Cockpit) -> None:
        gui = cockpit.gui
        with gui.add_folder("Flight"):
            self.text = gui.add_markdown("no pose yet")
            self.dial = gui.add_html(heading_dial(None))
        self._drawn = ("", "")

    def draw(self, now: Now) -> None:
        drawn = (numbers(now), heading_dial(None if now.flight is None else round(math.degrees(now.flight.yaw))))
        if drawn != self._drawn:  # (unchanged: nothing sent)
            self._drawn = drawn
            self.text.content, self.dial.content = drawn
