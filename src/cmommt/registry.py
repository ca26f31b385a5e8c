"""One registry mechanism for everything picked by name: backends, controllers, engines,
experiments.

A :class:`Registry` maps names to objects in registration order; registering a second,
different object under a taken name is a programming error, and looking up an unknown
name is a :class:`~cmommt.errors.ConfigError` naming the field and the choices.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Generic, TypeVar

from cmommt.errors import ConfigError

__all__ = ["Registry"]

T = TypeVar("T")


class Registry(Generic[T]):
    """Named objects of one kind.

    Parameters
    ----------
    kind : str
        What the objects are, for messages (``"controller"``).
    field : str, optional
        The user-facing field a bad name is reported under; ``kind`` by default.
    loader : callable, optional
        Called once before the first lookup, to import the modules whose import
        registers the built-in objects (so the registry module imports none of them).
    """

    def __init__(self, kind: str, field: str | None = None,
                 loader: Callable[[], object] | None = None) -> None:
        self.kind = kind
        self.field = field or kind
        self._loader = loader
        self._items: dict[str, T] = {}

    def _load(self) -> None:
        if self._loader is not None:
            loader, self._loader = self._loader, None
            loader()

    def add(self, name: str, obj: T) -> T:
        """Register ``obj`` under ``name`` (the one place to do it) and return it."""
        if not isinstance(name, str) or not name:
            raise TypeError(f"a {self.kind} needs a non-empty string name, got {name!r}")
        old = self._items.get(name)
        # A module imported twice (e.g. run as a script) re-registers an equal class.
        if old is not None and old is not obj and getattr(old, "__qualname__", old) != \
                getattr(obj, "__qualname__", obj):
            raise ValueError(f"{self.kind} name {name!r} is already registered by {getattr(old, '__qualname__', old)}")
        self._items[name] = obj
        return obj

    def get(self, name: str) -> T:
        """The object registered as ``name``."""
        self._load()
        try:
            return self._items[name]
        except (KeyError, TypeError):
            raise ConfigError(self.field, f"unknown {self.kind} {name!r}; choose from "
                              f"{', '.join(self._items)}") from None

    def names(self) -> list[str]:
        """Registered names in registration order."""
        self._load()
        return list(self._items)

    def values(self) -> list[T]:
        """Registered objects in registration order."""
        self._load()
        return list(self._items.values())

    def __contains__(self, name: object) -> bool:
        self._load()
        return name in self._items

    def __iter__(self) -> Iterator[str]:
        return iter(self.names())

    def __len__(self) -> int:
        self._load()
        return len(self._items)
