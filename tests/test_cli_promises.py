"""Issue 15 part 4: the command line keeps the README's promises. Each test runs the real
`minimu-ahrs` (python -m mavlink) in a subprocess: exit 2 for every usage error on one line,
1 for runtime failures, 0 for a clean stop; no traceback, no Python reprs, the user's own paths."""
from __future__ import annotations

import json
import os
from pathlib import Path
import signal
import subprocess
import sys

import pytest

from tests.support.recv import collect
from tests.support.unit import gcs_listening, gcs_port


def cli(*args: str, cwd: Path, timeout_s: float = 60.0, config: bool = False, **kw) -> subprocess.CompletedProcess:
    env = {**os.environ, "HOME": str(cwd), "XDG_CONFIG_HOME": str(cwd / ".config")}
    env.pop("MINIMU_AHRS_CONFIG", None)
    head = [] if config else ["--no-config"]
    return subprocess.run([sys.executable, "-m", "mavlink", *head, *args], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=timeout_s, **kw)


def one_clean_line(text: str) -> str:
    lines = [ln for ln in text.splitlines() if ln.strip()]
    assert len(lines) == 1, text
    assert "Traceback" not in text and "Errno" not in text and "('" not in text, text
    return lines[0]


@pytest.mark.parametrize("args, option", [
    (["serve", "--mavlink", "udpout:127.0.0.1"], "--mavlink"),
    (["serve", "--mavlink", "bogus:1.2.3.4:5"], "--mavlink"),
    (["serve", "--imu", "foo"], "--imu"),
    (["serve", "--imu", "sim:v4"], "--imu"),
    (["serve", "--sysid", "0"], "--sysid"),
    (["serve", "--sysid", "300"], "--sysid"),
    (["serve", "--compid", "x"], "--compid"),
    (["serve", "--secure", "udpin:1.2.3.4:5"], "--secure"),
    (["params", "--mavlink", "nowhere", "show"], "--mavlink"),
    (["monitor", "udpin:0.0.0.0"], "CONN"),
    (["service", "print", "--user", "nosuchuser-i15"], "--user"),
    (["replay", "--input", "x.csv", "--output", "y.csv", "--set", "AHRS_QF_TAU_ACC=1"], "--set"),
])
def test_every_usage_error_exits_2_on_one_line(tmp_path, monkeypatch, capsys, args, option):
    """In process (the same `main` the console script calls; the subprocess tests below show the
    console script itself keeps the codes): exit 2, one line on stderr naming the option."""
    from mavlink.cli import main
    (tmp_path / "x.csv").write_text("t,gx,gy,gz,ax,ay,az,mx,my,mz\n0,0,0,0,0,0,9.8,0.2,0,0.4\n")
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("HOME", str(tmp_path))
    try:
        code = main(["--no-config", *args])
    except SystemExit as done:                            # argparse's own exit
        code = done.code
    assert code == 2, capsys.readouterr().err
    err = "\n".join(ln for ln in capsys.readouterr().err.splitlines() if " INFO " not in ln)
    line = one_clean_line(err)
    assert option in line


def test_a_bad_config_value_exits_2_naming_file_table_and_key(tmp_path):
    cfg = tmp_path / "mine.toml"
    cfg.write_text("[serve]\nmavlink = 14550\n")
    done = cli("--config", str(cfg), "serve", cwd=tmp_path, config=True)
    assert done.returncode == 2
    line = one_clean_line(done.stderr)
    assert str(cfg) in line and "[serve] mavlink" in line


def test_replay_set_lists_the_filter_settings(tmp_path):
    (tmp_path / "x.csv").write_text("t,gx,gy,gz,ax,ay,az,mx,my,mz\n0,0,0,0,0,0,9.8,0.2,0,0.4\n")
    done = cli("replay", "--input", "x.csv", "--output", "y.csv", "--set", "tau=1", cwd=tmp_path)
    assert done.returncode == 2 and "tau_accel_s" in done.stderr and "TypeError" not in done.stderr


def test_version(tmp_path):
    done = cli("--version", cwd=tmp_path)
    assert done.returncode == 0 and done.stdout.startswith("minimu-ahrs ")


def test_quiet_on_a_closed_pipe(tmp_path):
    env = {**os.environ, "HOME": str(tmp_path)}
    proc = subprocess.Popen([sys.executable, "-m", "mavlink", "--no-config", "params", "--state-dir", str(tmp_path),
                             "metadata", "--format", "json"], cwd=tmp_path, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE)
    proc.stdout.read(10)
    proc.stdout.close()                                    # `| head -c 10`
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=60) == 0 and "Broken pipe" not in err and "Traceback" not in err, err


@pytest.mark.parametrize("content", [b"", b"\xfd\x00\x00\x00"])
def test_replay_of_a_log_without_samples_fails_and_writes_nothing(tmp_path, content):
    (tmp_path / "mavproxy.tlog").write_bytes(b"\x00" * 8 + content if content else b"")
    done = cli("replay", "--input", "mavproxy.tlog", "--output", "out.csv", cwd=tmp_path)
    assert done.returncode == 1 and "no sensor samples" in done.stderr, done.stderr
    assert not (tmp_path / "out.csv").exists()


def test_errors_name_the_users_file_not_a_temporary(tmp_path):
    (tmp_path / "x.csv").write_text("t,gx,gy,gz,ax,ay,az,mx,my,mz\n0,0,0,0,0,0,9.8,0.2,0,0.4\n")
    (tmp_path / "afile").write_text("")
    done = cli("replay", "--input", "x.csv", "--output", "afile/out.csv", cwd=tmp_path)
    assert done.returncode == 1
    assert "afile/out.csv" in done.stderr and ".tmp" not in done.stderr and "Errno" not in done.stderr


def test_runtime_failures_exit_1_in_words(tmp_path):
    serial = cli("serve", "--state-dir", "none", "--mavlink", "/dev/ttyNOPE-i15", cwd=tmp_path)
    assert serial.returncode == 1
    assert "cannot open serial port /dev/ttyNOPE-i15: No such file or directory" in serial.stderr
    assert "Errno" not in serial.stderr
    bus = cli("serve", "--state-dir", "none", "--imu", "/dev/i2c-97", cwd=tmp_path)
    assert bus.returncode == 1 and "/dev/i2c-97" in bus.stderr and "address 0x00" not in bus.stderr


def test_params_over_mavlink_with_no_unit_says_so_within_seconds(tmp_path):
    done = cli("params", "--mavlink", "udpin:127.0.0.1:0", "show", cwd=tmp_path, timeout_s=30)
    assert done.returncode == 1 and "no unit answered" in done.stderr


def test_params_show_leaves_a_corrupt_file_as_it_is(tmp_path):
    (tmp_path / "params.json").write_text("{broken")
    done = cli("params", "--state-dir", str(tmp_path), "show", cwd=tmp_path)
    assert done.returncode == 1 and "params.json" in done.stderr and "left as it is" in done.stderr
    assert (tmp_path / "params.json").read_text() == "{broken" and not list(tmp_path.glob("*.corrupt-*"))


def test_a_parm_line_may_end_in_a_comment(tmp_path):
    (tmp_path / "mine.parm").write_text("AHRS_FILTER 0   # the paper's filter\nMAG_DECL,0.1 # east\n")
    done = cli("params", "--state-dir", str(tmp_path), "import", "mine.parm", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert json.loads((tmp_path / "params.json").read_text())["params"]["AHRS_FILTER"] == 0


def test_serve_logs_normal_events_at_info_keeps_recordings_and_stops_cleanly(tmp_path):
    (tmp_path / "flight.tlog").write_bytes(b"an older flight")
    gcs = gcs_listening()
    env = {**os.environ, "HOME": str(tmp_path)}
    proc = subprocess.Popen([sys.executable, "-m", "mavlink", "--no-config", "serve", "--state-dir", "none",
                             "--record", "flight.tlog", "--mavlink", f"udpout:127.0.0.1:{gcs_port(gcs)}"],
                            cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert collect(gcs, "HEARTBEAT", 1, timeout_s=60)
    finally:
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=30)
        gcs.close()
    assert proc.returncode == 0, err
    assert (tmp_path / "flight-1.tlog").read_bytes() == b"an older flight"
    assert "kept as flight-1.tlog" in err
    assert "INFO minimu-ahrs.serve: serving sim" in err and "INFO minimu-ahrs.serve: stopped" in err
    assert " WARNING " not in err and " ERROR " not in err and "('" not in err, err


def test_report_prints_compass_offsets_in_the_parameters_unit():
    from mavlink.tools.calreport import build_report, samples_from_sim
    lines = build_report(*samples_from_sim(seed=2, tumble_s=30.0)).summary()
    assert any(ln.strip().startswith("COMPASS_OFS_X/Y/Z") and "mgauss" in ln for ln in lines), lines


def test_a_param_set_that_cannot_be_saved_is_answered_with_the_value_in_force(tmp_path):
    """Real sockets, real pymavlink: the state directory goes away under a running unit (replaced
    by a file), so the save fails; the PARAM_SET is undone and answered with the old value."""
    import shutil

    from pymavlink import mavutil

    from mavlink.unit.compose import UnitOptions
    from tests.support.recv import recv_match_until
    from tests.support.unit import running_unit
    state = tmp_path / "state"
    state.mkdir()
    with running_unit(["udpin:127.0.0.1:0"], options=UnitOptions(state_dir=str(state))) as unit:
        shutil.rmtree(state)
        state.write_text("not a directory")
        gcs = mavutil.mavlink_connection(f"udpout:127.0.0.1:{unit.link_port()}", source_system=255,
                                         source_component=190)
        try:
            gcs.mav.heartbeat_send(mavutil.mavlink.MAV_TYPE_GCS, mavutil.mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)
            gcs.mav.param_set_send(1, 1, b"MAG_DECL", 0.25, mavutil.mavlink.MAV_PARAM_TYPE_REAL32)
            echo = recv_match_until(gcs, 10.0, type="PARAM_VALUE", condition=lambda m: m.param_id == "MAG_DECL")
            said = recv_match_until(gcs, 10.0, type="STATUSTEXT", condition=lambda m: "not changed" in m.text)
        finally:
            gcs.close()
        assert echo.param_value == 0.0
        assert "MAG_DECL not changed" in said.text
        assert unit.service.registry.get("MAG_DECL") == 0.0


def test_serve_on_the_simulated_board_calibrates_from_pymavlink(tmp_path):
    """The README's `serve` (default simulated board with its person), pymavlink on real UDP:
    gyro and level calibrations are accepted and the gyro offsets are the board's bias."""
    import math

    from pymavlink import mavutil

    from ahrs.sim.errors import ErrorModel
    from tests.support.recv import recv_match_until
    gcs = gcs_listening()
    env = {**os.environ, "HOME": str(tmp_path)}
    proc = subprocess.Popen([sys.executable, "-m", "mavlink", "--no-config", "serve", "--seed", "3",
                             "--state-dir", str(tmp_path), "--mavlink", f"udpout:127.0.0.1:{gcs_port(gcs)}"],
                            cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    cal = mavutil.mavlink.MAV_CMD_PREFLIGHT_CALIBRATION
    try:
        first = recv_match_until(gcs, 60.0, type="ATTITUDE")
        assert abs(first.roll) < 0.5                                # not upside down
        results = {}
        for name, params in (("gyro", (1, 0, 0, 0, 0, 0, 0)), ("level", (0, 0, 0, 0, 2, 0, 0))):
            gcs.mav.command_long_send(1, 1, cal, 0, *params)
            ack = recv_match_until(gcs, 40.0, type="COMMAND_ACK",
                                   condition=lambda m: m.command == cal and m.result != mavutil.mavlink.MAV_RESULT_IN_PROGRESS)
            results[name] = ack.result
        gcs.mav.param_request_read_send(1, 1, b"INS_GYROFFS_X", -1)
        ofs = recv_match_until(gcs, 10.0, type="PARAM_VALUE", condition=lambda m: m.param_id == "INS_GYROFFS_X")
    finally:
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=30)
        gcs.close()
    assert results == {"gyro": 0, "level": 0}, err
    assert math.degrees(ofs.param_value) == pytest.approx(math.degrees(ErrorModel.datasheet(3).gyro.bias_rad_s[0]),
                                                          abs=0.1)
    assert proc.returncode == 0 and " ERROR " not in err
