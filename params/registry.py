"""The live parameter values: validation against the table, lookup by name and index, change events."""
from __future__ import annotations

from typing import Callable, Iterable, Mapping

from .errors import UnknownParam
from .table import TABLE, ParamSpec

Listener = Callable[[ParamSpec, float], None]


class Registry:
    def __init__(self, table: Iterable[ParamSpec] = TABLE, values: Mapping[str, float] | None = None):
        self.specs: tuple[ParamSpec, ...] = tuple(table)
        self._index = {spec.name: i for i, spec in enumerate(self.specs)}
        if len(self._index) != len(self.specs):
            raise ValueError("duplicate parameter names in the table")
        self._values = [float(spec.default) for spec in self.specs]
        self._listeners: list[Listener] = []
        for name, value in (values or {}).items():
            self.set(name, value, notify=False)

    def __len__(self) -> int:
        return len(self.specs)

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

    def set(self, name: str, value: float, notify: bool = True) -> float:
        """Validate and hold `value`; raises a ParamError (the old value stays) if refused."""
        i = self.index(name)
        spec = self.specs[i]
        v = spec.check(value)
        changed = v != self._values[i]
        self._values[i] = v
        if changed and notify:
            for listener in list(self._listeners):
                listener(spec, v)
        return v

    def subscribe(self, listener: Listener) -> None:
        self._listeners.append(listener)

    def items(self) -> list[tuple[ParamSpec, float]]:
        return list(zip(self.specs, self._values))
