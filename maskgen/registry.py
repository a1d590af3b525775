"""One name -> entry table, the mechanism behind maskgen's registries.

Entries are objects with a ``name``; they are kept in registration order, a name can be
registered once, and a lookup of an unknown name raises ``error`` listing the known ones.

>>> r = Registry("colour")
>>> from types import SimpleNamespace as E
>>> _ = r.add(E(name="red")); r.names()
('red',)
>>> r.get("blue")
Traceback (most recent call last):
...
maskgen.errors.MaskgenError: colour 'blue' must be one of red
"""
from __future__ import annotations

from typing import Generic, TypeVar

from maskgen.errors import MaskgenError

T = TypeVar("T")


class Registry(Generic[T]):
    """Entries of one ``kind`` by name (see the module docstring)."""

    def __init__(self, kind: str, error: type[Exception] = MaskgenError):
        self.kind, self.error = kind, error
        self._entries: dict[str, T] = {}

    def add(self, entry: T) -> T:
        name = entry.name
        if name in self._entries:
            raise ValueError(f"{self.kind} {name!r} is registered already")
        self._entries[name] = entry
        return entry

    def get(self, name: str) -> T:
        try:
            return self._entries[name]
        except KeyError:
            raise self.error(f"{self.kind} {name!r} must be one of {', '.join(self._entries)}") from None

    def names(self) -> tuple[str, ...]:
        return tuple(self._entries)

    def values(self) -> tuple[T, ...]:
        return tuple(self._entries.values())
