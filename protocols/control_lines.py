"""The emulated vehicle's control lines: what the station (or a person at a terminal) types on the
stdin of `beavis-gs sitl` to impair the link or change the simulated world, and the `truth` reply.

These are not radio traffic: a real Crazyflie has none of them. One line is one command, a word
and its numbers separated by spaces (`gust 1.5 0 3`). `parse` raises `ProtocolError`, and only
that, on a line it cannot read, naming what is wrong.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, ClassVar

from protocols.errors import ProtocolError

# The emulated vehicle's thermal camera (`sitl --thermal`, `serve --sim-thermal`): fitted and well, not
# fitted, or fitted and broken from power-on in one of the ways the app must survive.
THERMAL_SETTINGS = ("on", "off", "no-answer", "bad-eeprom", "stuck")


@dataclass(frozen=True)
class Loss:
    """Packet loss probability, both ways."""

    WORD: ClassVar[str] = "loss"
    USAGE: ClassVar[str] = "P"
    p: float


@dataclass(frozen=True)
class Latency:
    """Added one-way latency."""

    WORD: ClassVar[str] = "latency"
    USAGE: ClassVar[str] = "MS"
    ms: float


@dataclass(frozen=True)
class Cut:
    """The radio silent both ways for a while."""

    WORD: ClassVar[str] = "cut"
    USAGE: ClassVar[str] = "SECONDS"
    seconds: float


@dataclass(frozen=True)
class Corrupt:
    """Flip a random bit in this share of datagrams, both ways."""

    WORD: ClassVar[str] = "corrupt"
    USAGE: ClassVar[str] = "P"
    p: float


@dataclass(frozen=True)
class Gust:
    """A 1 - cos gust starting now."""

    WORD: ClassVar[str] = "gust"
    USAGE: ClassVar[str] = "VX VY SECONDS"
    vx_mps: float
    vy_mps: float
    duration_s: float


@dataclass(frozen=True)
class Obstacle:
    """A box on the floor (a table, a roof, the paper's acrylic sheet) from now for a while."""

    WORD: ClassVar[str] = "obstacle"
    USAGE: ClassVar[str] = "XMIN XMAX YMIN YMAX TOP SECONDS [CELSIUS]"
    x_min: float
    x_max: float
    y_min: float
    y_max: float
    top_m: float
    duration_s: float
    temp_c: float | None = None  # its top's temperature (the thermal camera sees it); None: the room's


@dataclass(frozen=True)
class Walker:
    """A person in the front camera's world: person ID (added, or moved if there) walks straight
    from (X, Y) along HEADING (deg from +x) at SPEED for LENGTH metres from now, then stands;
    speed 0 stands there facing HEADING."""

    WORD: ClassVar[str] = "person"
    USAGE: ClassVar[str] = "ID X Y HEADING_DEG SPEED_MPS [LENGTH_M]"
    person_id: int
    x: float
    y: float
    heading_deg: float
    speed_mps: float
    length_m: float = 20.0

    def __post_init__(self) -> None:
        if not (isinstance(self.person_id, int) and 0 <= self.person_id <= 255):
            raise ProtocolError(f"person: the id must be a whole number 0..255, got {self.person_id}")
        if not 0.0 <= self.speed_mps <= 3.0:
            raise ProtocolError(f"person: a person walks at 0..3 m/s, not {self.speed_mps}")
        if not 0.0 <= self.length_m <= 1000.0:
            raise ProtocolError(f"person: a walk of {self.length_m} m is refused (0..1000)")


@dataclass(frozen=True)
class TruthRequest:
    """Ask for the simulated vehicle's true state (answered by a `SimTruth` line where it was asked)."""

    WORD: ClassVar[str] = "truth"
    USAGE: ClassVar[str] = ""


@dataclass(frozen=True)
class Quit:
    """Power the emulated vehicle off (how a station stops the emulator it started: a crashed
    station never sends it, and the vehicle flies on as a real one would)."""

    WORD: ClassVar[str] = "quit"
    USAGE: ClassVar[str] = ""


SimCommand = Loss | Latency | Cut | Corrupt | Gust | Obstacle | Walker | TruthRequest | Quit
COMMANDS: dict[str, type[SimCommand]] = {
    c.WORD: c for c in (Loss, Latency, Cut, Corrupt, Gust, Obstacle, Walker, TruthRequest, Quit)}
USAGE = " | ".join(f"{c.WORD} {c.USAGE}".strip() for c in COMMANDS.values())


def encode(cmd: SimCommand) -> str:
    """One command as its line (no newline); an optional value left unset is left out."""
    values = [getattr(cmd, f.name) for f in dataclasses.fields(cmd)]
    return " ".join([cmd.WORD, *(str(v) for v in values if v is not None)])


def _numbers(words: list[str], what: str) -> list[float]:
    try:
        values = [float(w) for w in words]
    except ValueError:
        raise ProtocolError(f"{what}: expected numbers, got {' '.join(words)!r}") from None
    if not all(math.isfinite(v) for v in values):
        raise ProtocolError(f"{what}: numbers must be finite, got {' '.join(words)!r}")
    return values


def parse(line: str) -> SimCommand:
    """The command on one line."""
    words = line.split()
    if not words:
        raise ProtocolError("an empty line is no command")
    cls = COMMANDS.get(words[0])
    if cls is None:
        raise ProtocolError(f"unknown command {words[0]!r}")
    fields = dataclasses.fields(cls)
    required = sum(f.default is dataclasses.MISSING for f in fields)
    if not required <= len(words) - 1 <= len(fields):
        count = str(required) if required == len(fields) else f"{required} or {len(fields)}"
        raise ProtocolError(f"{cls.WORD} takes {count} number(s) ({cls.USAGE or 'none'}), got {len(words) - 1}")
    values: list[Any] = [int(v) if f.type == "int" and v.is_integer() else v
                         for f, v in zip(fields, _numbers(words[1:], cls.WORD), strict=False)]
    return cls(*values)


@dataclass(frozen=True)
class MotorFault:
    """Motor 1..4 keeps `health` of its thrust (0 stops it; motor 0 clears every fault). Not a
    control line: the station sends it over the radio, as the paper's wireless command does
    (appchannel.FaultInject)."""

    motor: int
    health: float = 0.0


Injection = MotorFault | Gust | Obstacle | Cut | Walker  # what a pilot may do to the emulated vehicle


@dataclass(frozen=True)
class SimTruth:
    """Where the simulated vehicle really is, what its motors get, and whether it is armed (the
    station flies on its estimate; tests and the emulator's own panel compare against this)."""

    WORD: ClassVar[str] = "truth"
    position_m: tuple[float, ...]
    pwm: tuple[int, ...]
    armed: bool

    def encode(self) -> str:
        pos = " ".join(f"{v:.4f}" for v in self.position_m)
        return f"{self.WORD} {pos} {' '.join(str(v) for v in self.pwm)} {int(self.armed)}"

    @classmethod
    def decode(cls, line: str) -> SimTruth:
        words = line.split()
        if words[:1] != [cls.WORD] or len(words) != 9 or words[8] not in ("0", "1"):
            raise ProtocolError(f"not a truth line: {line.strip()[:80]!r}")
        pos = _numbers(words[1:4], "truth position")
        try:
            pwm = tuple(int(w) for w in words[4:8])
        except ValueError:
            raise ProtocolError(f"truth: motor PWM must be whole numbers, got {' '.join(words[4:8])!r}") from None
        return cls((pos[0], pos[1], pos[2]), pwm, words[8] == "1")
