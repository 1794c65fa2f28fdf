"""PX4-style calibration narration: the `[cal] …` STATUSTEXT strings (reference/mavlink.md §6.f).

The exact strings of PX4's calibration_messages.h, which MAVSDK's parser and QGC's PX4 sensors page
read [SDK-cm][SDK-cp][QGC-px4s]. MAVSDK completes a calibration only on `calibration done: <word>`,
`calibration failed: <reason>` or `calibration cancelled` (clients.md §2.4), so every flow that
narrates ends with exactly one of them. Off unless CAL_NARRATE=1 or MAV_PROFILE=2 (PX4).
"""
from __future__ import annotations

from typing import Callable

from mavlink.protocol.codec import M

VERSION_STAMP = 2                    # "[cal] calibration started: 2 <kind>"; MAVSDK refuses other stamps
# ArduPilot's ACCELCAL_VEHICLE_POS -> PX4's side words (§6.f): down = right side up, up = upside
# down, front = nose down, back = tail down (nose up).
PX4_SIDES = {1: "down", 2: "left", 3: "right", 4: "front", 5: "back", 6: "up"}


class Narrator:
    """Posts `[cal]` texts through `post(text, severity)` when enabled; does nothing otherwise."""

    def __init__(self, post: Callable[[str, int], None], enabled: bool):
        self._post, self.enabled = post, enabled
        self._last_pct = -1

    def _say(self, text: str, severity: int = M.MAV_SEVERITY_INFO) -> None:
        if self.enabled:
            self._post(f"[cal] {text}", severity)

    def started(self, kind: str) -> None:
        self._last_pct = -1
        self._say(f"calibration started: {VERSION_STAMP} {kind}")

    def progress(self, pct: float) -> None:
        """`[cal] progress <N>`, only when the whole percentage changed."""
        n = max(0, min(100, int(pct)))
        if n != self._last_pct:
            self._last_pct = n
            self._say(f"progress <{n}>")

    def done(self, kind: str) -> None:
        self._say(f"calibration done: {kind}")

    def failed(self, reason: str) -> None:
        self._say(f"calibration failed: {reason}", M.MAV_SEVERITY_CRITICAL)

    def cancelled(self) -> None:
        self._say("calibration cancelled")

    def say(self, text: str) -> None:
        """Any other instruction (`[cal] <text>`), shown to the user by MAVSDK and QGC."""
        self._say(text)

    def pending(self, poses) -> None:
        self._say("pending: " + " ".join(PX4_SIDES[int(p)] for p in poses))

    def orientation_detected(self, pose: int) -> None:
        for _ in range(2):                      # PX4 sends it twice [PX-cr]
            self._say(f"{PX4_SIDES[int(pose)]} orientation detected")

    def side_done(self, pose: int) -> None:
        for _ in range(2):
            self._say(f"{PX4_SIDES[int(pose)]} side done, rotate to a different side")
