"""A read-only, hashable mapping for frozen records (scenarios, device tables).

``types.MappingProxyType`` is read-only but not hashable, so a frozen dataclass holding one
cannot be hashed; a plain ``dict`` field lets ``scenario.true_overrides["mp"] = ...`` mutate a
"frozen" scenario. :class:`FrozenMap` is neither.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping

__all__ = ["FrozenMap", "freeze"]


class FrozenMap(Mapping):
    """An immutable mapping with a hash (of its sorted items); equal to any mapping with the same items."""

    __slots__ = ("_data", "_hash")

    def __init__(self, items: Mapping | None = None) -> None:
        self._data = {key: freeze(value) for key, value in dict(items or {}).items()}
        self._hash = None

    def __getitem__(self, key):
        return self._data[key]

    def __iter__(self) -> Iterator:
        return iter(self._data)

    def __len__(self) -> int:
        return len(self._data)

    def __hash__(self) -> int:
        if self._hash is None:
            self._hash = hash(tuple(sorted(self._data.items(), key=lambda item: repr(item[0]))))
        return self._hash

    def __eq__(self, other) -> bool:
        return isinstance(other, Mapping) and dict(self._data) == dict(other)

    def __repr__(self) -> str:
        return f"FrozenMap({self._data!r})"

    def to_dict(self) -> dict:
        """A plain (mutable, JSON-ready) copy, nested maps included."""
        return {key: value.to_dict() if isinstance(value, FrozenMap) else value for key, value in self._data.items()}


def freeze(value):
    """Mappings become FrozenMap and lists tuples, recursively; other values are returned as they are."""
    if isinstance(value, FrozenMap):
        return value
    if isinstance(value, Mapping):
        return FrozenMap(value)
    if isinstance(value, list):
        return tuple(freeze(v) for v in value)
    return value
