"""The registry: validation, all-or-nothing writes, change and commit events."""
from __future__ import annotations

import math

import pytest

from params.errors import ParamError, UnknownParam
from params.registry import Registry
from params.table import f32


@pytest.fixture
def registry():
    return Registry()


def test_defaults_and_lookup(registry):
    assert registry.get("SR_ATTITUDE") == 25.0
    spec, value = registry.at(registry.index("AHRS_CF_P1"))
    assert spec.name == "AHRS_CF_P1" and value == f32(0.97)
    with pytest.raises(UnknownParam):
        registry.get("NOPE")
    with pytest.raises(UnknownParam):
        registry.at(len(registry))


@pytest.mark.parametrize("bad", [math.nan, math.inf, 1.5, -1.0])
def test_refused_value_changes_nothing(registry, bad):
    seen = []
    registry.subscribe(lambda s, v: seen.append(s.name))
    with pytest.raises(ParamError):
        registry.set("AHRS_CF_P1", bad)
    assert registry.get("AHRS_CF_P1") == f32(0.97) and seen == []


def test_set_many_is_all_or_nothing(registry):
    with pytest.raises(ParamError):
        registry.set_many({"INS_GYROFFS_X": 0.01, "INS_GYROFFS_Y": math.nan})
    assert registry.get("INS_GYROFFS_X") == 0.0
    with pytest.raises(UnknownParam):
        registry.set_many({"INS_GYROFFS_X": 0.01, "NOPE": 1})
    assert registry.get("INS_GYROFFS_X") == 0.0


def test_events_once_per_change_and_one_commit(registry):
    changes, commits = [], []
    registry.subscribe(lambda s, v: changes.append((s.name, v)))
    registry.subscribe_commit(lambda specs: commits.append([s.name for s in specs]))
    registry.set_many({"INS_GYROFFS_X": 0.25, "INS_GYROFFS_Y": 0.0, "INS_GYROFFS_Z": -0.5})
    assert changes == [("INS_GYROFFS_X", 0.25), ("INS_GYROFFS_Z", -0.5)]
    assert commits == [["INS_GYROFFS_X", "INS_GYROFFS_Z"]]
    registry.set("INS_GYROFFS_X", 0.25)                       # no change: no events
    assert len(commits) == 1


def test_values_held_as_float32(registry):
    assert registry.set("AHRS_CF_P1", 0.95) == f32(0.95)
    assert registry.non_defaults() == {"AHRS_CF_P1": f32(0.95)}


def test_reset(registry):
    registry.set_many({"INS_GYROFFS_X": 0.1, "SR_ATTITUDE": 5})
    assert registry.reset(["INS_GYROFFS_X", "INS_GYROFFS_Y"]) == ["INS_GYROFFS_X"]
    assert registry.get("SR_ATTITUDE") == 5
    registry.reset()
    assert registry.non_defaults() == {}
