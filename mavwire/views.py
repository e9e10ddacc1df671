"""The light read-only message views :mod:`mavwire.codec` decodes into (pymavlink's read API on a namedtuple).

A class per message type is made at run time, so this stays interpreted when ``codec`` is compiled (mypyc builds
classes it can see in the source).
"""
from __future__ import annotations

from collections import namedtuple
from typing import Any


def view_class(msg_id: int, name: str, fields: list[str]) -> Any:
    """A namedtuple class of ``fields`` plus the frame's source ids, answering ``get_msgId``, ``get_type``,
    ``get_srcSystem`` and ``get_srcComponent`` as a pymavlink message does."""

    class View(namedtuple(name.lower(), [*fields, "src_system_", "src_component_"])):  # type: ignore[misc]
        __slots__ = ()

        def get_msgId(self) -> int:  # noqa: N802 (pymavlink's name)
            return msg_id

        def get_type(self) -> str:
            return name

        def get_srcSystem(self) -> int:  # noqa: N802
            return self.src_system_  # type: ignore[attr-defined]  # a field of the dynamic namedtuple

        def get_srcComponent(self) -> int:  # noqa: N802
            return self.src_component_  # type: ignore[attr-defined]

    View.__name__ = f"{name}_view"
    return View
