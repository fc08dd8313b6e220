"""Registries of named plug-ins (avoidance rules, team controllers): register by name, look up by name."""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from typing import Generic, TypeVar

from mjdmc.errors import ConfigError

T = TypeVar("T")


class Registry(Generic[T]):
    """Entries of one kind (`kind`, e.g. "avoidance rule") by name; `key` is the scenario key that
    names one (e.g. "avoidance.method"), used in errors; `reserved` names cannot be registered.

    `built_in` maps names to "module:attribute": entries registered from the start whose module is
    imported when the entry is first looked up (`get`), so that a low layer can name an entry a higher
    layer defines without importing it.  Registering such a name needs `replace=True`, as for any entry."""

    def __init__(self, kind: str, key: str, reserved: tuple[str, ...] = (),
                 built_in: Mapping[str, str] | None = None):
        self.kind, self.key, self.reserved = kind, key, reserved
        self._entries: dict[str, T] = {}
        self._built_in: dict[str, str] = dict(built_in or {})

    def add(self, name: str, entry: T, replace: bool = False) -> T:
        if not isinstance(name, str) or not name.isidentifier() or name in self.reserved:
            extra = f" other than {', '.join(map(repr, self.reserved))}" if self.reserved else ""
            raise ConfigError(f"{self.kind} name: expected an identifier{extra}, got {name!r}")
        if (name in self._entries or name in self._built_in) and not replace:
            raise ConfigError(f"{self.kind} {name!r} is registered already (pass replace=True)")
        self._built_in.pop(name, None)
        self._entries[name] = entry
        return entry

    def decorator(self, name: str, make: Callable[[Callable], T], replace: bool = False):
        """A decorator registering `make(f)` under `name` and returning f."""
        def register(f):
            self.add(name, make(f), replace)
            return f
        return register

    def check(self, name: str) -> None:
        """ConfigError naming the scenario key unless `name` is registered (importing nothing)."""
        if name not in self._entries and name not in self._built_in:
            allowed = [*self.reserved, *self.names()]
            raise ConfigError(f"{self.key}: expected one of the registered {self.kind}s {allowed}, got {name!r}")

    def get(self, name: str) -> T:
        """The entry `name` (ConfigError naming the scenario key if there is none)."""
        self.check(name)
        if name in self._built_in:
            module, _, attribute = self._built_in[name].partition(":")
            self._entries[name] = getattr(importlib.import_module(module), attribute)
            del self._built_in[name]
        return self._entries[name]

    def pending(self, name: str) -> bool:
        """Whether `name` is a built-in entry whose module is not imported yet."""
        return name in self._built_in

    def names(self) -> list[str]:
        return sorted({*self._entries, *self._built_in})
