"""The backend registry: registration, lookup by name, which are installed."""

from __future__ import annotations

from typing import TypeVar

from cmommt.errors import UsageError
from cmommt.registry import Registry
from cmommt.solvers.base import Backend

__all__ = ["BACKENDS", "available_backends", "get_backend", "installed_backends", "register_backend"]


BACKENDS: Registry[type[Backend]] = Registry("backend")


B = TypeVar("B", bound=type[Backend])


def register_backend(cls: B) -> B:
    """Class decorator adding a :class:`Backend` subclass to the registry under ``cls.name``."""
    if not (isinstance(cls, type) and issubclass(cls, Backend)):
        raise TypeError(f"register_backend expects a Backend subclass, got {cls!r}")
    BACKENDS.add(getattr(cls, "name", None), cls)  # type: ignore[arg-type]
    return cls


def available_backends() -> list[str]:
    """Names of all registered backends, installed or not, in registration order."""
    return BACKENDS.names()


def installed_backends() -> list[str]:
    """Names of the registered backends whose solver module imports."""
    return [name for name in BACKENDS.names() if BACKENDS.get(name).is_installed()]


def get_backend(name: str) -> type[Backend]:
    """The backend class registered as ``name``.

    Raises
    ------
    ConfigError
        (a :class:`~cmommt.errors.UsageError`) for an unknown name, listing the known ones.
    UsageError
        When the backend is registered but its solver is not installed.
    """
    cls = BACKENDS.get(name)
    if not cls.is_installed():
        raise UsageError(f"backend '{name}' is registered but {cls.module_name} is not installed; "
                         f"{cls.install_hint()}")
    return cls
