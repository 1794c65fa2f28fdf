"""The simulated MinIMU-9: truth motion, an error model, register-level chips behind the bus seam.

Imported only by tests, benchmarks and `--imu sim`.
"""
