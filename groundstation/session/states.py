"""The flight session's states and the transitions between them: a pure table (docs/SERVICE.md
describes each state), and the refusal a command gets when the state does not allow it."""

from __future__ import annotations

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


# What each command needs: the one place that says what a state allows (the API and the UI ask it,
# the session refuses by it). Each entry: the command's name in a refusal, and its states.
ALLOWED: dict[str, tuple[str, frozenset[SessionState]]] = {
    "arm": ("arm", frozenset({S.DISARMED, S.LANDED, S.EMERGENCY_STOPPED})),
    "disarm": ("disarm", frozenset({S.ARMED, S.LANDED, S.EMERGENCY_STOPPED, S.DISARMED})),
    "clear_faults": ("clearing faults", frozenset({S.DISARMED, S.LANDED, S.EMERGENCY_STOPPED})),
    "takeoff": ("take-off", frozenset({S.ARMED})),
    "start_mission": ("starting a mission", frozenset({S.ARMED, S.HOLDING})),
    "pause": ("pause", frozenset({S.MISSION})),
    "resume": ("resume", frozenset({S.HOLDING})),
    "skip": ("skip", frozenset({S.MISSION, S.HOLDING})),
    "track": ("tracking", frozenset({S.HOLDING, S.MISSION, S.TRACKING})),
    "track_stop": ("stopping tracking", frozenset({S.TRACKING})),
    "return_home": ("return", frozenset({S.HOLDING, S.MISSION, S.TRACKING, S.LANDING})),
    "land": ("land", frozenset({S.HOLDING, S.MISSION, S.TRACKING, S.RETURNING})),
    "emergency_stop": ("emergency stop", frozenset(set(S) - {S.DISCONNECTED, S.CONNECTING, S.EMERGENCY_STOPPED})),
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
    """The commands ALLOWED lets run in `state`, in its order."""
    return tuple(command for command, (_, states) in ALLOWED.items() if state in states)


def require(state: SessionState, command: str) -> None:
    """Refuse `command` unless ALLOWED lets it run in `state`, naming the states that do."""
    what, states = ALLOWED[command]
    if state not in states:
        names = ", ".join(sorted(s.value for s in states))
        raise CommandRefused(f"{what} is not possible while {state.value} (only while {names})")
