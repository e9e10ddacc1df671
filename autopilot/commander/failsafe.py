"""Failsafe engine (pure; PX4's commander/failsafe/framework): of the actions the policy proposes, the most severe
wins (NONE < WARN < HOLD < RTL < LAND < TERMINATE), and each condition is announced when it begins ("failsafe: …",
or "failsafe warning: …" when it only warns) and when it clears; a condition is its reason without the bracketed
detail (``condition_key``). What each condition proposes is the policy's (``failsafe_policy.py``); applying the
decision — a new, more severe action once, termination final — is the commander's. Unit-tested table by table with injected time.
"""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

from autopilot.commander.failsafe_policy import FailsafePolicy
from autopilot.core.cycle import FailsafeDecision, FailsafeInputs
from autopilot.core.types import FailsafeAction as Action


def condition_key(reason: str) -> str:
    """A condition's identity: its reason up to the detail in brackets, so that "emergency geofence breach (outside
    inclusion polygon 1)" stays the same condition when the nearest fence changes (the detail is said, not keyed)."""
    return reason.split(" (", 1)[0]


class FailsafeEngine:
    def __init__(self) -> None:
        self._active: dict[str, str] = {}  # the conditions announced and not cleared yet: key -> reason announced

    def decide(self, proposals: list[tuple[Action, str]]) -> FailsafeDecision:
        """The decision of this failsafe cycle from the policy's (action, reason) proposals."""
        ranked = sorted(proposals, key=lambda c: -c[0])
        now: dict[str, str] = {}
        for _, n in ranked:
            now.setdefault(condition_key(n), n)
        warn_only = ({condition_key(n) for a, n in ranked if a <= Action.WARN}
                     - {condition_key(n) for a, n in ranked if a > Action.WARN})
        # a condition whose action only warns is announced as a warning (PX4's "Failsafe warning: …")
        began = sorted(k for k in now if k not in self._active)
        events = [f"failsafe warning: {now[k]}" if k in warn_only else f"failsafe: {now[k]}" for k in began]
        events += [f"failsafe cleared: {self._active[k]}" for k in sorted(self._active) if k not in now]
        self._active = {k: self._active.get(k, n) for k, n in now.items()}
        return FailsafeDecision(ranked[0][0] if ranked else Action.NONE, tuple(n for _, n in ranked), tuple(events))


class FailsafeMonitor:
    """The policy and the engine together: ``update`` once per failsafe cycle (50 Hz)."""

    def __init__(self, values: dict[str, float]) -> None:
        self.policy = FailsafePolicy(values)
        self.engine = FailsafeEngine()

    def configure(self, values: dict[str, float]) -> None:
        """New parameter values (thresholds and actions), in force from the next update; latches are kept."""
        self.policy.p = dict(values)

    @property
    def terminated(self) -> bool:
        return self.policy.terminated

    def update(self, i: FailsafeInputs) -> FailsafeDecision:
        return self.engine.decide(self.policy.propose(i))
