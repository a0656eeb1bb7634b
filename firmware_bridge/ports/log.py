"""The log port: the variable TOC, log blocks as cflib creates and starts them, and the data packets
they produce each tick. Errors are the firmware's errno replies."""

from __future__ import annotations

import errno
import struct
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

from firmware_bridge.ports import Reply
from firmware_bridge.ports.toc import Toc
from protocols.crtp import LogChannel, LogCommand, Port
from protocols.logblocks import CTYPE, FORMAT, MAX_VALUE_BYTES, VALUE_RANGE, LogType


@dataclass(frozen=True)
class LogVariable:
    name: str  # group.name
    type: LogType  # how the firmware stores it
    get: Callable[[], float]


@dataclass
class _Block:
    variables: list[tuple[int, LogType]] = field(default_factory=list)  # (toc id, fetch type)
    period_ticks: int = 0
    started: bool = False
    countdown: int = 0

    def size(self) -> int:
        return sum(struct.calcsize(FORMAT[t]) for _, t in self.variables)


def _saturate(x: float, ctype: str) -> int:
    lo, hi = VALUE_RANGE[ctype]
    return int(min(max(int(x), lo), hi))


class LogPort:
    MAX_BLOCKS = 16
    MAX_VARIABLES = 128

    def __init__(self, variables: Sequence[LogVariable]) -> None:
        self.variables = list(variables)
        self.toc = Toc(
            Port.LOG, [(v.name, int(v.type)) for v in self.variables], bytes([self.MAX_BLOCKS, self.MAX_VARIABLES])
        )
        self.blocks: dict[int, _Block] = {}
        self._commands: dict[int, Callable[[int, int, bytes], list[Reply]]] = {
            LogCommand.CREATE_BLOCK_V2: self._add,
            LogCommand.APPEND_BLOCK_V2: self._add,
            LogCommand.START_LOGGING: self._start,
            LogCommand.STOP_LOGGING: self._stop,
            LogCommand.DELETE_BLOCK: self._delete,
        }

    def handle(self, channel: int, payload: bytes) -> list[Reply]:
        if channel == LogChannel.TOC:
            return self.toc.handle(payload)
        if channel != LogChannel.SETTINGS:
            return []
        cmd = payload[0]
        if cmd == LogCommand.RESET_LOGGING:
            self.blocks.clear()
            return [self._reply(cmd, 0, 0)]
        block_id = payload[1]
        handler = self._commands.get(cmd)
        if handler is None:
            return [self._reply(cmd, block_id, errno.ENOENT)]
        return handler(cmd, block_id, payload[2:])

    @staticmethod
    def _reply(cmd: int, block_id: int, status: int) -> Reply:
        return (Port.LOG, LogChannel.SETTINGS, bytes([cmd, block_id, status]))

    def _add(self, cmd: int, block_id: int, entries: bytes) -> list[Reply]:
        """Create a block, or append variables to one (v2 entries: type byte, 16-bit TOC id)."""
        create = cmd == LogCommand.CREATE_BLOCK_V2
        if create and block_id in self.blocks:
            return [self._reply(cmd, block_id, errno.EEXIST)]
        if not create and block_id not in self.blocks:
            return [self._reply(cmd, block_id, errno.ENOENT)]
        if create and len(self.blocks) >= self.MAX_BLOCKS:
            return [self._reply(cmd, block_id, errno.ENOMEM)]
        # Whole (type, id) entries only, as the firmware's log.c counts them ((size - 2) / 3): cflib ends a
        # block's first packet with the type byte of the entry that did not fit, and sends it again next.
        entries = entries[: len(entries) - len(entries) % 3]
        new = []
        for k in range(0, len(entries), 3):
            fetch, ident = entries[k] & 0x0F, struct.unpack("<H", entries[k + 1 : k + 3])[0]
            if ident >= len(self.variables) or fetch not in FORMAT:
                return [self._reply(cmd, block_id, errno.ENOENT)]
            new.append((ident, LogType(fetch)))
        block = self.blocks.get(block_id, _Block())
        trial = _Block(block.variables + new)
        if trial.size() > MAX_VALUE_BYTES:
            return [self._reply(cmd, block_id, errno.E2BIG)]
        if sum(len(b.variables) for b in self.blocks.values()) + len(new) > self.MAX_VARIABLES:
            return [self._reply(cmd, block_id, errno.ENOMEM)]
        block.variables = trial.variables
        self.blocks[block_id] = block
        return [self._reply(cmd, block_id, 0)]

    def _start(self, cmd: int, block_id: int, rest: bytes) -> list[Reply]:
        """Start a block; its period comes in 10 ms units."""
        block = self.blocks.get(block_id)
        if block is None:
            return [self._reply(cmd, block_id, errno.ENOENT)]
        period = rest[0] if rest else 0
        if period < 1:
            return [self._reply(cmd, block_id, errno.EINVAL)]
        block.period_ticks, block.started, block.countdown = period, True, period
        return [self._reply(cmd, block_id, 0)]

    def _stop(self, cmd: int, block_id: int, rest: bytes) -> list[Reply]:
        block = self.blocks.get(block_id)
        if block is None:
            return [self._reply(cmd, block_id, errno.ENOENT)]
        block.started = False
        return [self._reply(cmd, block_id, 0)]

    def _delete(self, cmd: int, block_id: int, rest: bytes) -> list[Reply]:
        if self.blocks.pop(block_id, None) is None:
            return [self._reply(cmd, block_id, errno.ENOENT)]
        return [self._reply(cmd, block_id, 0)]

    def tick(self, stamp_ms: int) -> list[Reply]:
        """The data packets of every started block that falls due this tick."""
        out: list[Reply] = []
        for block_id, block in self.blocks.items():
            if not block.started:
                continue
            block.countdown -= 1
            if block.countdown > 0:
                continue
            block.countdown = block.period_ticks
            body = b"".join(struct.pack("<" + FORMAT[t], self._value(i, t)) for i, t in block.variables)
            out.append(
                (Port.LOG, LogChannel.LOGDATA, bytes([block_id]) + (stamp_ms & 0xFFFFFF).to_bytes(3, "little") + body)
            )
        return out

    def _value(self, ident: int, fetch: LogType) -> float:
        """The variable as the firmware converts it: held in its stored type (integers saturate),
        then converted to the fetch type."""
        var = self.variables[ident]
        x = var.get()
        if var.type not in (LogType.FLOAT, LogType.FP16):
            x = _saturate(x, CTYPE[var.type])
        if fetch in (LogType.FLOAT, LogType.FP16):
            return float(min(max(x, -65504.0), 65504.0)) if fetch == LogType.FP16 else float(x)
        return _saturate(x, CTYPE[fetch])
