"""Wire encoding: REAL32 out always; PARAM_SET's float decoded per the table (mavlink.md §5.2)."""
from __future__ import annotations

import math
import struct

import pytest

from params import encoding
from params.errors import ParamTypeError
from params.registry import Registry

R = Registry()
INT, FLOAT = R.spec("AHRS_ORIENT"), R.spec("AHRS_CF_P1")


def bytewise(value: int, fmt: str = "<i") -> float:
    return struct.unpack("<f", struct.pack(fmt, value).ljust(4, b"\0"))[0]


@pytest.mark.parametrize("spec", R.specs, ids=lambda s: s.name)
def test_every_param_goes_out_as_real32_plain_number(spec):
    assert encoding.to_wire(spec, spec.default_held) == (spec.default_held, encoding.REAL32)


def test_real32_in_is_the_number():
    assert encoding.from_wire(FLOAT, 0.5, encoding.REAL32) == 0.5
    assert encoding.from_wire(INT, 2.0, encoding.REAL32) == 2.0
    assert math.isnan(encoding.from_wire(FLOAT, math.nan, encoding.REAL32))    # the table refuses it


@pytest.mark.parametrize("ptype,fmt", [(encoding.INT32, "<i"), (encoding.UINT8, "<B"), (encoding.INT16, "<h")])
def test_integer_types_accept_c_cast_and_bytewise(ptype, fmt):
    assert encoding.from_wire(INT, 2.0, ptype) == 2.0                             # C-cast (MAVProxy)
    assert encoding.from_wire(INT, bytewise(2, fmt), ptype) == 2.0                # bytewise (MAVSDK, QGC)
    assert encoding.from_wire(INT, bytewise(0, fmt), ptype) == 0.0


def test_wrong_types_refused():
    for ptype in (encoding.INT32, encoding.UINT8):
        with pytest.raises(ParamTypeError):
            encoding.from_wire(FLOAT, 1.0, ptype)                                 # a float param
    for ptype in (encoding.REAL64, encoding.INT64, encoding.UINT64, 0, 99):
        with pytest.raises(ParamTypeError):
            encoding.from_wire(INT, 1.0, ptype)
    with pytest.raises(ParamTypeError):
        encoding.from_wire(INT, bytewise(70000, "<i"), encoding.UINT8)            # does not fit a byte
