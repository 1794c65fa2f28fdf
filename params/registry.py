"""The live parameter values: validation against the table, lookup by name and index, change events.

Two kinds of listener:
- `subscribe(fn(spec, value))`: once per value that changed (e.g. broadcast a PARAM_VALUE);
- `subscribe_commit(fn(changed_specs))`: once per write that changed anything, after every value
  of that write is held (e.g. save the file once, rebuild a calibration model once).

Writes are all-or-nothing: `set_many` validates every value before holding any, so a refused
write leaves every value as it was. Not thread-safe: one writer (the service loop, STYLE §4.8).
"""
from __future__ import annotations

from typing import Callable, Iterable, Mapping

from .errors import UnknownParam
from .table import TABLE, ParamSpec

Listener = Callable[[ParamSpec, float], None]
CommitListener = Callable[[tuple[ParamSpec, ...]], None]


class Registry:
    def __init__(self, table: Iterable[ParamSpec] = TABLE, values: Mapping[str, float] | None = None):
        self.specs: tuple[ParamSpec, ...] = tuple(table)
        self._index = {spec.name: i for i, spec in enumerate(self.specs)}
        if len(self._index) != len(self.specs):
            raise ValueError("duplicate parameter names in the table")
        self._values = [spec.default_held for spec in self.specs]
        self._listeners: list[Listener] = []
        self._commit_listeners: list[CommitListener] = []
        if values:
            self.set_many(values, notify=False)

    def __len__(self) -> int:
        return len(self.specs)

    def __contains__(self, name: object) -> bool:
        return name in self._index

    def spec(self, name: str) -> ParamSpec:
        return self.specs[self.index(name)]

    def index(self, name: str) -> int:
        try:
            return self._index[name]
        except KeyError:
            raise UnknownParam(f"no parameter named {name!r}") from None

    def get(self, name: str) -> float:
        return self._values[self.index(name)]

    def get_int(self, name: str) -> int:
        return int(self.get(name))

    def at(self, index: int) -> tuple[ParamSpec, float]:
        if not 0 <= index < len(self.specs):
            raise UnknownParam(f"no parameter at index {index} (there are {len(self.specs)})")
        return self.specs[index], self._values[index]

    def is_default(self, name: str) -> bool:
        i = self.index(name)
        return self._values[i] == self.specs[i].default_held

    def set(self, name: str, value: float, notify: bool = True) -> float:
        """Validate and hold `value`; returns the value held. Raises a ParamError (nothing changes)."""
        return self.set_many({name: value}, notify)[name]

    def set_many(self, values: Mapping[str, float], notify: bool = True) -> dict[str, float]:
        """Validate every value, then hold them all; raises the first ParamError, changing nothing."""
        checked = [(self.index(name), self.specs[self.index(name)].check(value)) for name, value in values.items()]
        changed: list[ParamSpec] = []
        for i, v in checked:
            if v != self._values[i]:
                self._values[i] = v
                changed.append(self.specs[i])
        if notify and changed:
            for spec in changed:
                for listener in list(self._listeners):
                    listener(spec, self._values[self._index[spec.name]])
            for commit in list(self._commit_listeners):
                commit(tuple(changed))
        return {self.specs[i].name: v for i, v in checked}

    def reset(self, names: Iterable[str] | None = None, notify: bool = True) -> list[str]:
        """Back to defaults (all, or `names`); returns the names that changed."""
        specs = self.specs if names is None else tuple(self.spec(n) for n in names)
        before = {s.name: self.get(s.name) for s in specs}
        self.set_many({s.name: s.default_held for s in specs}, notify)
        return [n for n, v in before.items() if v != self.get(n)]

    def non_defaults(self) -> dict[str, float]:
        return {s.name: v for s, v in zip(self.specs, self._values) if v != s.default_held}

    def subscribe(self, listener: Listener) -> None:
        self._listeners.append(listener)

    def subscribe_commit(self, listener: CommitListener, first: bool = False) -> None:
        """`first`: run before the listeners already there (storage: a value is on disk before
        anyone announces it)."""
        if first:
            self._commit_listeners.insert(0, listener)
        else:
            self._commit_listeners.append(listener)

    def items(self) -> list[tuple[ParamSpec, float]]:
        return list(zip(self.specs, self._values))

    def values(self) -> dict[str, float]:
        return {s.name: v for s, v in zip(self.specs, self._values)}
