"""Registries of named plug-ins (avoidance rules, team controllers): register by name, look up by name."""

from __future__ import annotations

from collections.abc import Callable
from typing import Generic, TypeVar

from mjdmc.errors import ConfigError

T = TypeVar("T")


class Registry(Generic[T]):
    """Entries of one kind (`kind`, e.g. "avoidance rule") by name; `key` is the scenario key that
    names one (e.g. "avoidance.method"), used in errors; `reserved` names cannot be registered."""

    def __init__(self, kind: str, key: str, reserved: tuple[str, ...] = ()):
        self.kind, self.key, self.reserved = kind, key, reserved
        self._entries: dict[str, T] = {}

    def add(self, name: str, entry: T, replace: bool = False) -> T:
        if not isinstance(name, str) or not name.isidentifier() or name in self.reserved:
            extra = f" other than {', '.join(map(repr, self.reserved))}" if self.reserved else ""
            raise ConfigError(f"{self.kind} name: expected an identifier{extra}, got {name!r}")
        if name in self._entries and not replace:
            raise ConfigError(f"{self.kind} {name!r} is registered already (pass replace=True)")
        self._entries[name] = entry
        return entry

    def decorator(self, name: str, make: Callable[[Callable], T], replace: bool = False):
        """A decorator registering `make(f)` under `name` and returning f."""
        def register(f):
            self.add(name, make(f), replace)
            return f
        return register

    def get(self, name: str) -> T:
        """The entry `name` (ConfigError naming the scenario key if there is none)."""
        if name not in self._entries:
            allowed = [*self.reserved, *sorted(self._entries)]
            raise ConfigError(f"{self.key}: expected one of the registered {self.kind}s {allowed}, got {name!r}")
        return self._entries[name]

    def names(self) -> list[str]:
        return sorted(self._entries)
