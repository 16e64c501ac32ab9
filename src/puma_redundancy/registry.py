"""A name → factory registry with errors that list the valid names."""

from __future__ import annotations

from typing import Callable, Generic, TypeVar

from .errors import UnknownName

T = TypeVar("T")


def _same_definition(a, b) -> bool:
    """Two factories from the same definition (a notebook cell or module run again)."""
    return (getattr(a, "__module__", None), getattr(a, "__qualname__", None)) == \
        (getattr(b, "__module__", None), getattr(b, "__qualname__", None))


class Registry(Generic[T]):
    """Maps names to factories; ``register`` is a class or function decorator."""

    def __init__(self, kind: str):
        self.kind = kind
        self._items: dict[str, Callable[..., T]] = {}

    def register(self, name: str, replace: bool = False):
        """Register the decorated factory as ``name`` and set its ``registered_name``.

        A name already taken by another definition raises ValueError unless ``replace``;
        the same definition registered again (a notebook cell run twice, a module
        reloaded) replaces the old one."""

        def deco(factory):
            old = self._items.get(name)
            if old is not None and not replace and not _same_definition(old, factory):
                raise ValueError(f"{self.kind} {name!r} is already registered by "
                                 f"{old.__module__}.{old.__qualname__}; pass replace=True to replace it")
            self._items[name] = factory
            factory.registered_name = name
            return factory

        return deco

    def get(self, name: str) -> Callable[..., T]:
        try:
            return self._items[name]
        except KeyError:
            raise UnknownName(self.kind, name, self._items) from None

    def names(self) -> list[str]:
        return sorted(self._items)

    def __contains__(self, name: str) -> bool:
        return name in self._items
