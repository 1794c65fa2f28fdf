"""Where mavproxy.py is: beside this Python first (a venv used without activating it, as the
README's `.venv/bin/python -m pytest`), then on PATH. None if MAVProxy is not installed."""
from __future__ import annotations

import os
import shutil
import sys

MAVPROXY = shutil.which("mavproxy.py", path=os.pathsep.join([os.path.dirname(sys.executable),
                                                              os.environ.get("PATH", "")]))
