"""Named implementations that a task config chooses by a key (`relation.kind`, `success.placement`)."""

from __future__ import annotations

from typing import Callable, Generic, Iterator, TypeVar

from rndf.errors import RndfError

T = TypeVar("T")


class Registry(Generic[T]):
    """`key` is the config key that names an entry; looking up an unknown name is a one-line
    RndfError naming the key, the name and the known choices."""

    def __init__(self, key: str):
        self.key = key
        self._entries: dict[str, T] = {}

    def register(self, name: str) -> Callable[[T], T]:
        def add(entry: T) -> T:
            if name in self._entries:
                raise ValueError(f"{self.key} '{name}' is registered twice")
            self._entries[name] = entry
            return entry
        return add

    def __getitem__(self, name: str) -> T:
        if name not in self._entries:
            raise RndfError(f"{self.key} '{name}' is not one of {', '.join(self._entries)}")
        return self._entries[name]

    def __contains__(self, name: object) -> bool:
        return name in self._entries

    def __iter__(self) -> Iterator[str]:
        return iter(self._entries)
