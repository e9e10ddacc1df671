"""``Record``: the value semantics of a NamedTuple on a plain class, for the records built every control cycle.

A NamedTuple is built through ``type.__call__`` → ``__new__`` (interpreted) → ``tuple.__new__``, ~300 ns even from
compiled code, and its fields are read through descriptors; a plain class compiled by mypyc is built and read
natively (~35 ns; docs/performance.md §2). The per-cycle records (``autopilot/core/cycle.py`` and the task and
mode records) subclass this instead. Each subclass lists its fields once in ``_fields``, in ``__init__`` order, and
assigns each exactly once in ``__init__``; nothing assigns a field afterwards (they are values, as NamedTuples were),
and ``_replace`` makes a changed copy. Equality, hashing, iteration and repr go by the fields in order; a
record is not a tuple (it never equals one, and it has no indexing).
"""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

from typing import Any, ClassVar, Iterator


class Record:
    _fields: ClassVar[tuple[str, ...]] = ()

    def _values(self) -> tuple[Any, ...]:
        """The field values in order (what a NamedTuple would hold)."""
        return tuple([getattr(self, f) for f in self._fields])

    def __iter__(self) -> Iterator[Any]:
        """The field values in order (``any(health)``, unpacking), as a NamedTuple iterates."""
        return iter(self._values())

    def __eq__(self, other: object) -> bool:
        """Equal to a record of the same class with equal fields (never to a plain tuple)."""
        return type(other) is type(self) and isinstance(other, Record) and self._values() == other._values()

    def __ne__(self, other: object) -> bool:
        return not self.__eq__(other)

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        """Copy and pickle by rebuilding from the field values (``_fields`` is the constructor's order)."""
        return type(self), self._values()

    def __hash__(self) -> int:
        return hash((type(self).__qualname__, self._values()))

    def __repr__(self) -> str:
        inner = ", ".join([f"{f}={getattr(self, f)!r}" for f in self._fields])
        return f"{type(self).__name__}({inner})"

    def _asdict(self) -> dict[str, Any]:
        return {f: getattr(self, f) for f in self._fields}

    def _replace(self, **changes: Any) -> Any:
        """A copy with some fields changed (NamedTuple's ``_replace``); an unknown field is a TypeError."""
        unknown = set(changes) - set(self._fields)
        if unknown:
            raise TypeError(f"{type(self).__name__} has no field(s) {sorted(unknown)}")
        kwargs = self._asdict()
        kwargs.update(changes)
        return type(self)(**kwargs)
