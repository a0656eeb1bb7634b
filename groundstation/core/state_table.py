"""The flight session's states and the transitions between them: a pure table (docs/SERVICE.md
describes each state), and the refusal a command gets when the state does not allow it (the
commands' states are `protocols.commands`')."""

from __future__ import annotations

from protocols.commands import COMMANDS
from protocols.states import SessionState

S = SessionState
AIRBORNE = frozenset({S.HOLDING, S.MISSION, S.TRACKING, S.RETURNING, S.FAULT_RECOVERY, S.LANDING})
ON_THE_GROUND = frozenset({S.DISARMED, S.ARMED, S.LANDED, S.EMERGENCY_STOPPED})
_ANY_LOSS = {S.DISCONNECTED, S.EMERGENCY_STOPPED}
TRANSITIONS: dict[SessionState, frozenset[SessionState]] = {
    S.DISCONNECTED: frozenset({S.CONNECTING, S.DISARMED, S.HOLDING, S.FAULT_RECOVERY, S.EMERGENCY_STOPPED}),
    S.CONNECTING: frozenset({S.DISARMED, S.HOLDING, S.DISCONNECTED}),  # (holding: found in the air)
    S.DISARMED: frozenset({S.ARMED} | _ANY_LOSS),
    S.ARMED: frozenset({S.DISARMED, S.HOLDING, S.MISSION} | _ANY_LOSS),
    S.HOLDING: frozenset({S.MISSION, S.TRACKING, S.RETURNING, S.LANDING, S.FAULT_RECOVERY} | _ANY_LOSS),
    S.MISSION: frozenset({S.HOLDING, S.TRACKING, S.RETURNING, S.LANDING, S.FAULT_RECOVERY} | _ANY_LOSS),
    S.TRACKING: frozenset({S.HOLDING, S.TRACKING, S.RETURNING, S.LANDING, S.FAULT_RECOVERY} | _ANY_LOSS),
    S.RETURNING: frozenset({S.LANDING, S.FAULT_RECOVERY} | _ANY_LOSS),
    S.LANDING: frozenset({S.LANDED, S.RETURNING, S.FAULT_RECOVERY} | _ANY_LOSS),
    S.FAULT_RECOVERY: frozenset({S.LANDED} | _ANY_LOSS),
    S.LANDED: frozenset({S.ARMED, S.DISARMED} | _ANY_LOSS),
    S.EMERGENCY_STOPPED: frozenset({S.ARMED, S.DISARMED, S.DISCONNECTED}),
}


class CommandRefused(Exception):
    """A command the session cannot carry out now; `reason` says why, `status` is the HTTP status
    the API answers with (409 by default: not in this state)."""

    def __init__(self, reason: str, status: int = 409) -> None:
        super().__init__(reason)
        self.reason = reason
        self.status = status


def check_transition(frm: SessionState, to: SessionState) -> None:
    if to not in TRANSITIONS[frm]:
        raise CommandRefused(f"cannot go from {frm.value} to {to.value}")


def allowed(state: SessionState) -> tuple[str, ...]:
    """The commands the table (`protocols.commands`) lets run in `state`, in its order."""
    return tuple(name for name, c in COMMANDS.items() if state in c.states)


def require(state: SessionState, command: str) -> None:
    """Refuse `command` unless the table lets it run in `state`, naming the states that do."""
    c = COMMANDS[command]
    if state not in c.states:
        names = ", ".join(sorted(s.value for s in c.states))
        raise CommandRefused(f"{c.noun} is not possible while {state.value} (only while {names})")
