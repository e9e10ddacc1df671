"""``Sample``: value semantics (equality, hash, repr, copy) for the simulator's per-step records, on a
plain class.

A NamedTuple is built through an interpreted ``__new__`` (~300 ns even from compiled code); a plain class
compiled by mypyc is built and read natively (~35 ns, docs/performance.md §2). The records built every
step (the IMU, magnetometer and barometer samples and the ``SensorFrame`` holding them) subclass this. Each
lists its fields in ``_fields``, in ``__init__`` order, and assigns each once in ``__init__``: they are
values, never changed after. (The autopilot has the same idea in its own ``core/record.py``: the two
processes share no code, only the wire.)
"""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

from typing import Any, ClassVar, Iterator


class Sample:
    _fields: ClassVar[tuple[str, ...]] = ()

    def _values(self) -> tuple[Any, ...]:
        return tuple([getattr(self, f) for f in self._fields])

    def __iter__(self) -> Iterator[Any]:
        return iter(self._values())

    def __eq__(self, other: object) -> bool:
        """Equal to a sample of the same class with equal fields."""
        return type(other) is type(self) and isinstance(other, Sample) and self._values() == other._values()

    def __ne__(self, other: object) -> bool:
        return not self.__eq__(other)

    def __hash__(self) -> int:
        return hash((type(self).__qualname__, self._values()))

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        """Copy and pickle by rebuilding from the field values."""
        return type(self), self._values()

    def __repr__(self) -> str:
        inner = ", ".join([f"{f}={getattr(self, f)!r}" for f in self._fields])
        return f"{type(self).__name__}({inner})"
