"""What a test can do to a running simulated unit: move the board, break a chip, read the truth.

`Controls(service, sim)` holds the operations; every one takes and returns plain JSON values, so
the same code serves the in-process unit (called on the unit's own thread, unit.py) and the
subprocess (called by its control loop, child.py). `OPS` names the public operations.

Motion goes through the simulator's operator (ahrs/sim/operator.py): each action starts at the
present from where the board is, turns smoothly (the gyro sees the turn, as on a real board)
and never rewrites the past, so `truth(time_boot_ms)` for a message already received stays right.
Each motion operation returns `done_ms`: the unit's time_boot_ms at which the board is where it
was asked to be (None for an endless motion); messages stamped from then on show the new truth.

Faults are the simulator's chip switches (ahrs/sim/chip.py ChipFaults) plus an earth-fixed
magnet (an extra field in World.field_ned_gauss, like a loudspeaker on the desk).
"""
from __future__ import annotations

import math

from ahrs import frames, quat
from ahrs.sim.board import ROLES
from ahrs.sim.motion import Rest, Script, Spin, Still, Turn
from ahrs.sim.operator import ACCELCAL_POSES, POSES
from mavlink.protocol import telemetry
from mavlink.testing.truth import Truth
from mavlink.unit.settings import trim_angles

OPS = ("hold", "place", "turn", "follow", "tumble", "stop_moving", "truth", "gyro_bias_rad_s",
       "stick_axis", "saturate_axis", "nack", "remove_chip", "restore_chip", "magnet", "clear_faults",
       "time_boot_ms")
FACES = tuple(ACCELCAL_POSES) + POSES
# Turn axes by name: the vehicle's body axes (FRD) or the vertical (NED down).
AXES = {"roll": ((1.0, 0.0, 0.0), "body"), "pitch": ((0.0, 1.0, 0.0), "body"),
        "yaw": ((0.0, 0.0, 1.0), "body"), "heading": ((0.0, 0.0, 1.0), "ned")}


def _axis_index(axis) -> int:
    if isinstance(axis, str) and axis.lower() in ("x", "y", "z"):
        return "xyz".index(axis.lower())
    if axis in (0, 1, 2):
        return int(axis)
    raise ValueError(f"axis must be 'x', 'y', 'z' or 0, 1, 2, not {axis!r}")


def _role(sensor: str) -> str:
    if sensor not in ROLES:
        raise ValueError(f"sensor must be one of {', '.join(ROLES)}, not {sensor!r}")
    return sensor


class Controls:
    def __init__(self, service, sim):
        self.service, self.sim = service, sim
        self.operator = sim.operator()
        self.clock = service.clock
        self._earth_field_gauss = sim.world.field_ned_gauss
        self.scheduled: list[tuple[float, object]] = []     # (clock s, fn()) timed actions (NACK bursts)

    # -- frames: the unit's own mounting and declination, as set now -------------------------------
    def _mount(self):
        reg = self.service.registry
        return frames.trimmed_mounting(reg.get_int("AHRS_ORIENT"), *trim_angles(reg))

    def _body(self, q_ned_sensor):
        return frames.body_attitude(frames.true_north(q_ned_sensor, self.service.registry.get("MAG_DECL")),
                                    self._mount())

    def _sensor(self, q_ned_body):
        """The inverse of `_body`: the sensor orientation that the unit reports as `q_ned_body`."""
        q_true = quat.mul(q_ned_body, quat.conj(self._mount()))
        return quat.normalize(frames.true_north(q_true, -self.service.registry.get("MAG_DECL")))

    def _done_ms(self, until_s: float) -> int | None:
        """The time_boot_ms of clock time `until_s` (rounded up), None for never."""
        return None if math.isinf(until_s) else int(math.ceil((until_s - self.service.t_boot_s) * 1000.0))

    # -- motion ------------------------------------------------------------------------------------
    def hold(self, roll_deg: float = 0.0, pitch_deg: float = 0.0, yaw_deg: float | None = None,
             turn_s: float = 1.0) -> int | None:
        """Turn smoothly (in `turn_s`) to this attitude, as ATTITUDE reports it, and hold it;
        `yaw_deg` None keeps the present heading."""
        if yaw_deg is None:
            yaw_deg = math.degrees(quat.to_euler_zyx(self._body(self.operator.current()))[2])
        target = self._sensor(quat.from_euler_zyx(math.radians(roll_deg), math.radians(pitch_deg),
                                                  math.radians(yaw_deg)))
        return self._done_ms(self.operator.place(target, duration_s=turn_s, settle_s=0.0))

    def place(self, face: str, heading_deg: float = 0.0, turn_s: float = 2.0) -> int | None:
        """Put the board on a face and hold it there: an accelerometer-calibration pose (level,
        left, right, nosedown, noseup, back; identity mounting) or a sensor pose (x_up ... z_down)."""
        if face not in FACES:
            raise ValueError(f"unknown face {face!r}; choose one of {', '.join(FACES)}")
        pose = ACCELCAL_POSES.get(face, face)
        return self._done_ms(self.operator.place(pose, heading_deg, duration_s=turn_s, settle_s=0.0))

    def turn(self, rate_dps: float, axis="heading", duration_s: float | None = None) -> int | None:
        """Turn at a constant rate about `axis` ("roll", "pitch", "yaw": body axes; "heading":
        the vertical; or a body-frame vector) for `duration_s` (None: until told otherwise)."""
        if isinstance(axis, str):
            if axis not in AXES:
                raise ValueError(f"axis must be one of {', '.join(AXES)} or a vector, not {axis!r}")
            vec, frame = AXES[axis]
        else:
            vec, frame = tuple(float(v) for v in axis), "body"
            if len(vec) != 3 or not any(vec):
                raise ValueError(f"a turn axis needs three components, not all zero: {axis!r}")
        if frame == "body":                  # body axis -> sensor axis through the mounting
            vec, frame = quat.rotate(self._mount(), vec), "sensor"
        motion = Spin(vec, rate_dps, math.inf if duration_s is None else duration_s, frame,
                      start=self.operator.current())
        until_s = self.operator.follow(motion)
        return None if duration_s is None else self._done_ms(until_s)

    def follow(self, steps: list, loop: bool = False) -> int | None:
        """A scripted motion from where the board is: steps are {"rest": s} or {"turn": [x, y, z],
        "deg": a, "s": t, "frame": "sensor"|"ned"} (sensor-frame or NED axis, ahrs/sim/motion.py)."""
        script = Script([_step(s) for s in steps], start=self.operator.current(), loop=loop)
        until_s = self.operator.follow(script)
        return None if loop else self._done_ms(until_s)

    def tumble(self, duration_s: float = 60.0, seed: int = 0, peak_rate_dps: float = 90.0) -> int | None:
        """Tumble smoothly through every orientation (magnetometer calibration), then stop."""
        return self._done_ms(self.operator.tumble(duration_s, seed, peak_rate_dps))

    def stop_moving(self) -> int:
        """Stop where the board is now."""
        self.operator.follow(Still(self.operator.current()))
        return self._done_ms(self.clock.now_s())

    # -- truth -------------------------------------------------------------------------------------
    def time_boot_ms(self) -> int:
        return self.service.time_boot_ms()

    def truth(self, time_boot_ms: int | None = None) -> dict:
        """The truth at `time_boot_ms` (an ATTITUDE's stamp; None: now), see truth.py."""
        if time_boot_ms is None:
            time_boot_ms = self.service.time_boot_ms()
        state = self.sim.world.truth(self.service.t_boot_s + time_boot_ms / 1000.0)
        rate = telemetry.rotate_to_body(self._mount(), state.omega_sensor_rad_s)
        return Truth.of(time_boot_ms, self._body(state.q_ned_sensor), rate).to_json()

    def gyro_bias_rad_s(self) -> list[float]:
        """The gyro's true zero-rate offset now (sensor frame, rad/s): what a gyro calibration
        should store in INS_GYROFFS_X/Y/Z (it is zero with the errors "none" and "noise")."""
        return list(self.sim.world.gyro_bias_rad_s(self.clock.now_s()))

    # -- faults ------------------------------------------------------------------------------------
    def stick_axis(self, sensor: str, axis) -> None:
        """Freeze one output axis of a chip at its present value (the unit notices it once the
        axis had shown noise: errors "noise" or "typical")."""
        self.sim.faults(_role(sensor)).stuck_axis = _axis_index(axis)

    def saturate_axis(self, sensor: str, axis) -> None:
        """Pin one output axis of a chip at the end of its range."""
        self.sim.faults(_role(sensor)).saturate_axis = _axis_index(axis)

    def nack(self, sensor: str, rate: float = 1.0, duration_s: float | None = None) -> None:
        """The chip fails this fraction of its bus transactions (NACK), for `duration_s` (None:
        until cleared); a burst then ends by itself."""
        if not 0.0 <= rate <= 1.0:
            raise ValueError(f"a NACK rate is a probability in 0..1, not {rate!r}")
        faults = self.sim.faults(_role(sensor))
        faults.nack_rate = float(rate)
        if duration_s is not None:
            self.scheduled.append((self.clock.now_s() + duration_s, lambda: setattr(faults, "nack_rate", 0.0)))

    def remove_chip(self, sensor: str) -> None:
        """Take the chip off the bus (it stops answering; on a v3, v5 or v6 one chip does two jobs)."""
        self.sim.faults(_role(sensor)).present = False

    def restore_chip(self, sensor: str) -> None:
        """Put it back, powered up from its reset values (the unit configures it again)."""
        self.sim.faults(_role(sensor)).present = True

    def magnet(self, field_ned_gauss=(0.3, 0.0, 0.0)) -> None:
        """A magnet near the board, fixed to the earth: this field (NED, gauss) adds to the
        earth's; (0, 0, 0) takes it away. Within the magnetometer's range it pulls the heading
        (unless the filter rejects the changed strength or dip); beyond it the axes saturate."""
        f = tuple(float(v) for v in field_ned_gauss)
        e = self._earth_field_gauss
        self.sim.world.field_ned_gauss = (e[0] + f[0], e[1] + f[1], e[2] + f[2])

    def clear_faults(self) -> None:
        """Every chip back to normal and the magnet taken away."""
        self.sim.clear_faults()
        self.sim.world.field_ned_gauss = self._earth_field_gauss
        self.scheduled.clear()

    # -- timed actions -----------------------------------------------------------------------------
    def run_due(self, now_s: float) -> float | None:
        """Run the timed actions due at `now_s`; the clock time of the next one, or None."""
        due = [a for a in self.scheduled if a[0] <= now_s]
        self.scheduled = [a for a in self.scheduled if a[0] > now_s]
        for _, fn in due:
            fn()
        return min((t for t, _ in self.scheduled), default=None)


def _step(d):
    if isinstance(d, (Rest, Turn)):
        return d
    if not isinstance(d, dict):
        raise ValueError(f"a script step is {{'rest': s}} or {{'turn': axis, 'deg': a, 's': t}}, not {d!r}")
    if "rest" in d:
        return Rest(float(d["rest"]))
    if "turn" in d:
        return Turn(tuple(float(v) for v in d["turn"]), float(d["deg"]), float(d["s"]), d.get("frame", "sensor"))
    raise ValueError(f"a script step is {{'rest': s}} or {{'turn': axis, 'deg': a, 's': t}}, not {d!r}")


def step_json(step) -> dict:
    """A Rest or Turn (ahrs.sim.motion) as the JSON step `follow` takes."""
    if isinstance(step, Rest):
        return {"rest": step.duration_s}
    if isinstance(step, Turn):
        return {"turn": list(step.axis), "deg": step.angle_deg, "s": step.duration_s, "frame": step.frame}
    if isinstance(step, dict):
        return step
    raise ValueError(f"not a script step: {step!r}")
