""".parm import/export, checked against pymavlink's own reader/writer (what MAVProxy uses)."""
from __future__ import annotations

from pymavlink import mavparm

from params.parm import parse_parm, render_parm
from params.registry import Registry
from params.table import f32


def test_export_then_import_round_trips_exactly():
    registry = Registry()
    registry.set_many({"INS_GYROFFS_X": 1.2345e-4, "COMPASS_OFS_Y": -87.5, "SYSID_THISMAV": 42})
    text = render_parm(registry.items(), header="test")
    parsed = parse_parm(text)
    assert parsed.problems == []
    assert {n: registry.spec(n).check(v) for n, v in parsed.values.items()} == registry.values()
    assert "SYSID_THISMAV    42\n" in text and text.startswith("# test\n")


def test_pymavlink_reads_our_file(tmp_path):
    registry = Registry()
    registry.set("AHRS_CF_P1", 0.95)
    path = tmp_path / "unit.parm"
    path.write_text(render_parm(registry.items()))
    parm = mavparm.MAVParmDict()
    assert parm.load(str(path), use_excludes=False)
    assert len(parm) == len(registry)
    assert f32(parm["AHRS_CF_P1"]) == registry.get("AHRS_CF_P1")


def test_we_read_pymavlink_and_mission_planner_files(tmp_path):
    parm = mavparm.MAVParmDict()
    parm["SR_ATTITUDE"] = 12.0
    parm["MAG_DECL"] = 0.2
    path = tmp_path / "mav.parm"
    parm.save(str(path), wildcard="*", verbose=False)
    assert parse_parm(path.read_text()).values == {"MAG_DECL": 0.2, "SR_ATTITUDE": 12.0}
    mp = "# Mission Planner\nSR_ATTITUDE,12\n\nAHRS_ORIENT,0x2\nSYSID_SW_MREV 5\n"
    assert parse_parm(mp).values == {"SR_ATTITUDE": 12.0, "AHRS_ORIENT": 2.0}


def test_problems_are_reported_by_line():
    parsed = parse_parm("SR_ATTITUDE 12\nBROKEN\nMAG_DECL abc\nA B C\n")
    assert parsed.values == {"SR_ATTITUDE": 12.0}
    assert [p.split(":")[0] for p in parsed.problems] == ["line 2", "line 3", "line 4"]
