"""The table holds to its rules (STYLE §4.6, reference mavlink.md §5.1, §5.6)."""
from __future__ import annotations

import math
import re

import pytest

from params.errors import ParamOutOfRange, ParamTypeError
from params.table import GROUPS, TABLE, UNITS, Kind, f32, f32_repr

# The indexes are public (param_index): this prefix may only ever be appended to.
FROZEN_PREFIX = (
    "SYSID_THISMAV", "MAV_COMPID", "MAV_PROFILE", "SR_ATTITUDE", "SR_ATT_QUAT", "SR_SCALED_IMU",
    "SR_RAW_IMU", "SR_SYS_STATUS", "SR_VFR_HUD", "AHRS_ORIENT", "MAG_DECL", "AHRS_FILTER", "AHRS_CF_P1",
    "AHRS_CF_P1_AZ", "AHRS_CF_TILT", "AHRS_GYRO_TH", "AHRS_QF_TAU_ACC", "AHRS_QF_TAU_MAG",
    "AHRS_QF_TAU_BIAS", "AHRS_QF_BIAS_MAX", "AHRS_QF_MAG_REJ", "INS_GYROFFS_X", "INS_GYROFFS_Y",
    "INS_GYROFFS_Z", "CAL_GYR_TH_X", "CAL_GYR_TH_Y", "CAL_GYR_TH_Z", "INS_ACCOFFS_X", "INS_ACCOFFS_Y",
    "INS_ACCOFFS_Z", "INS_ACCSCAL_X", "INS_ACCSCAL_Y", "INS_ACCSCAL_Z", "CAL_ACC_XY", "CAL_ACC_XZ",
    "CAL_ACC_YX", "CAL_ACC_YZ", "CAL_ACC_ZX", "CAL_ACC_ZY", "COMPASS_OFS_X", "COMPASS_OFS_Y",
    "COMPASS_OFS_Z", "COMPASS_DIA_X", "COMPASS_DIA_Y", "COMPASS_DIA_Z", "COMPASS_ODI_X", "COMPASS_ODI_Y",
    "COMPASS_ODI_Z", "AHRS_TRIM_X", "AHRS_TRIM_Y", "SR_STREAM_REQ",
)


def test_indexes_are_append_only():
    assert tuple(s.name for s in TABLE[:len(FROZEN_PREFIX)]) == FROZEN_PREFIX


def test_names_unique_short_upper_snake():
    names = [s.name for s in TABLE]
    assert len(names) == len(set(names))
    for name in names:
        assert len(name) <= 16 and re.fullmatch(r"[A-Z][A-Z0-9_]*", name), name


@pytest.mark.parametrize("spec", TABLE, ids=lambda s: s.name)
def test_each_spec_is_well_formed(spec):
    assert spec.unit in UNITS
    assert spec.group in GROUPS
    assert spec.doc and spec.doc == spec.doc.strip()
    assert spec.min <= spec.default <= spec.max
    assert spec.check(spec.default) == spec.default_held          # default within range, held as f32
    if spec.kind is Kind.INT:
        for x in (spec.default, spec.min, spec.max):
            assert x == int(x) and abs(x) <= 2 ** 24               # exact in a float32 (REAL32 on the wire)


def test_covers_what_the_issue_lists():
    names = {s.name for s in TABLE}
    required = {"SYSID_THISMAV", "AHRS_FILTER", "AHRS_CF_P1", "AHRS_ORIENT", "MAG_DECL", "AHRS_TRIM_X",
                "AHRS_TRIM_Y", "AHRS_GYRO_TH"}
    for prefix in ("INS_GYROFFS", "CAL_GYR_TH", "INS_ACCOFFS", "INS_ACCSCAL", "COMPASS_OFS", "COMPASS_DIA",
                   "COMPASS_ODI"):
        required |= {f"{prefix}_{a}" for a in "XYZ"}
    assert required <= names
    accel = [n for n in names if n.startswith(("INS_ACCOFFS", "INS_ACCSCAL", "CAL_ACC_"))]
    assert len(accel) == 12                                             # eq. 1-3's 12 parameters
    assert any(n.startswith("SR_") for n in names)


def test_check_rejects_what_it_must():
    spec = next(s for s in TABLE if s.name == "AHRS_CF_P1")
    for bad, err in ((math.nan, ParamTypeError), (math.inf, ParamTypeError), (-math.inf, ParamTypeError),
                     (1.5, ParamOutOfRange), (-0.01, ParamOutOfRange), ("0.5", ParamTypeError),
                     (True, ParamTypeError), (1e300, ParamOutOfRange)):
        with pytest.raises(err):
            spec.check(bad)
    integer = next(s for s in TABLE if s.name == "SYSID_THISMAV")
    with pytest.raises(ParamTypeError):
        integer.check(2.5)
    assert integer.check(7.0) == 7.0


def test_float32_limits_are_inside_their_range():
    decl = next(s for s in TABLE if s.name == "MAG_DECL")
    assert decl.check(f32(math.pi)) == f32(math.pi)                    # a GCS sends the float32 of pi


def test_f32_repr_is_shortest_and_exact():
    assert f32_repr(f32(0.95)) == "0.95"
    assert f32_repr(3.0) == "3"
    for x in (f32(1e-7), f32(-123.456), f32(math.radians(0.5))):
        assert f32(float(f32_repr(x))) == x
    assert f32_repr(0.1) == repr(0.1)                                  # not a float32: every digit kept
