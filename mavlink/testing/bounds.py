"""What a test can rely on, in seconds and degrees: generous, for a busy CI machine.

Measured by bench/bench_testing_unit.py on a loaded two-core machine (six test suites at once);
each bound is several times the worst time measured there (the figures are in that script's
docstring). A test that waits longer than these has found a bug, not a slow machine.

START_S           start_unit() returns within this (the subprocess imports numpy and pymavlink).
FIRST_ATTITUDE_S  the first ATTITUDE arrives within this of the client's first message (udp) or
                  connection (tcp), after start_unit() returned.
CONVERGE_S        after a motion call returned `done_ms` (the time_boot_ms at which the board
                  is there), every ATTITUDE stamped from done_ms + CONVERGE_S on is within
                  CONVERGE_DEG (whole rotation, `Truth.error_deg`) of the truth at its own
                  stamp while the board is still. With
                  errors="typical" (uncalibrated) use CONVERGE_TYPICAL_DEG: the accelerometer's
                  bias and misalignment tilt the estimate until it is calibrated.
FAULT_S           a fault (stick_axis, saturate_axis, nack with rate 1, remove_chip; a magnet
                  beyond the magnetometer's range) clears that sensor's bit in SYS_STATUS
                  onboard_control_sensors_health and is named in a STATUSTEXT within this; so is
                  the recovery after clear_faults() or restore_chip(). Stuck axes are noticed
                  only on a noisy axis (errors "noise" or "typical").
GYRO_CAL_S        a gyro calibration (MAV_CMD_PREFLIGHT_CALIBRATION p1 = 1) of a still board ends
                  with its final COMMAND_ACK within this.
CALL_S            a control call (hold, truth, nack, ...) returns within this.
STOP_S            stop() returns within this, with its thread, socket and process gone.
"""
START_S = 30.0
FIRST_ATTITUDE_S = 10.0
CONVERGE_S = 10.0
CONVERGE_DEG = 2.0
CONVERGE_TYPICAL_DEG = 5.0
FAULT_S = 10.0
GYRO_CAL_S = 30.0
CALL_S = 10.0
STOP_S = 10.0
