"""minimu-ahrs MAVLink side: the unit as a MAVLink component, in five sub-packages by job.

- `mavlink.protocol` — MAVLink on the wire: codec, links, signing, the parameter, command,
  streaming, FTP and STATUSTEXT protocols, telemetry encoders, tlogs. Knows no running unit.
- `mavlink.unit` — the running unit: the event loop (`service`), the sample path (`sampler`),
  health and sensor faults, parameters ⇄ models (`settings`, `live`), calibration over MAVLink
  (`calibration/`) and the composition root (`compose.build_unit`).
- `mavlink.tools` — what is not MAVLink: the calibration report and its plots, the paper's
  experiments, the monitor's view.
- `mavlink.cli` — the `minimu-ahrs` command line and its configuration file.
- `mavlink.testing` — for users' own tests: the simulated unit on a port of its own, its truth,
  motion and fault controls, and the pytest plugin (`minimu_unit`). Nothing else imports it.

Imports point one way: cli → tools, unit → protocol → `ahrs`, `params` (enforced by
tests/test_layering.py). Neither `ahrs` nor `params` imports this package.
"""
