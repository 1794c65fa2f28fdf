"""The README's quick start, as a new user runs it: a fresh clone, its first command literally
(a virtual environment inside the clone, `pip install .`), then `minimu-ahrs serve` streaming to
a ground station (here pymavlink).

Slow-ish (a real pip install: about 20 s with a warm pip cache), kept in the default run.
"""
from __future__ import annotations

import os
import shutil
import signal
import subprocess
import re
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def fresh_copy(dest: Path) -> Path:
    """A clone of the committed tree (what a user gets), or a copy when this is not a git checkout."""
    if (REPO / ".git").exists() and shutil.which("git"):
        subprocess.run(["git", "clone", "--quiet", str(REPO), str(dest)], check=True, timeout=120)
    else:
        shutil.copytree(REPO, dest, ignore=shutil.ignore_patterns(".git", "*.egg-info", "__pycache__", "build"))
    return dest


def readme_commands() -> list[str]:
    """The two commands of the README's quick start, as written."""
    text = (REPO / "README.md").read_text(encoding="utf-8")
    quick = text[text.index("## Quick start"):text.index("## Running it")]
    return re.findall(r"```sh\n(.+?)\n```", quick)


def test_the_quick_start_makes_its_own_environment_and_ci_runs_its_test_command():
    serve, test = readme_commands()
    assert serve == "python3 -m venv .venv && .venv/bin/pip install . && .venv/bin/minimu-ahrs serve"
    assert test.startswith("python3 -m venv .venv && .venv/bin/pip install '.[test]'")
    ci = (REPO / ".ci" / "run").read_text(encoding="utf-8").splitlines()
    assert test in ci, "`.ci/run` must run the README's test command exactly"


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """The README's first command in a fresh clone, up to its `serve` (run below with a test link)."""
    root = tmp_path_factory.mktemp("quickstart")
    repo = fresh_copy(root / "minimu-ahrs")
    serve = readme_commands()[0]
    install, _, tail = serve.rpartition(" && ")
    assert tail == ".venv/bin/minimu-ahrs serve"
    started = time.monotonic()
    subprocess.run(install.replace("pip install", "pip install --quiet --disable-pip-version-check"),
                   shell=True, check=True, timeout=600, cwd=repo)
    print(f"{install} took {time.monotonic() - started:.1f} s")
    return repo / ".venv" / ("Scripts" if os.name == "nt" else "bin"), root


@pytest.mark.slow
def test_help_lists_every_command(installed):
    bin_dir, root = installed
    done = subprocess.run([str(bin_dir / "minimu-ahrs"), "--help"], capture_output=True, text=True, timeout=60,
                          cwd=root)
    assert done.returncode == 0, done.stderr
    for command in ("serve", "replay", "probe", "monitor", "service", "report", "reproduce"):
        assert command in done.stdout
    for command in ("serve", "replay", "probe", "monitor", "service", "report", "reproduce"):
        sub = subprocess.run([str(bin_dir / "minimu-ahrs"), command, "--help"], capture_output=True, text=True,
                             timeout=60, cwd=root)
        assert sub.returncode == 0 and "usage: minimu-ahrs" in sub.stdout, (command, sub.stderr)


@pytest.mark.slow
def test_serve_streams_to_a_ground_station_and_stops_cleanly(installed):
    from tests.support.unit import collect, gcs_listening, gcs_port
    bin_dir, root = installed
    gcs = gcs_listening()
    proc = subprocess.Popen([str(bin_dir / "minimu-ahrs"), "--no-config", "serve", "--mavlink",
                             f"udpout:127.0.0.1:{gcs_port(gcs)}"], cwd=root,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert collect(gcs, "HEARTBEAT", 1, timeout_s=60)
        assert len(collect(gcs, "ATTITUDE", 10, timeout_s=30)) == 10
    finally:
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=30)
        gcs.close()
    assert proc.returncode == 0, err


@pytest.mark.slow
def test_the_installed_service_needs_no_matplotlib(installed):
    bin_dir, root = installed
    code = "import importlib.util, sys; sys.exit(importlib.util.find_spec('matplotlib') is not None)"
    has_mpl = subprocess.run([str(bin_dir / "python"), "-c", code], cwd=root).returncode
    assert has_mpl == 0                      # not pulled in by `pip install .`
    done = subprocess.run([str(bin_dir / "minimu-ahrs"), "--no-config", "reproduce", "--out", str(root / "f")],
                          capture_output=True, text=True, timeout=60, cwd=root)
    assert done.returncode == 1 and "pip install 'minimu-ahrs[plot]'" in done.stderr
