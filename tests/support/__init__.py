"""The one set of test helpers (issue 14). Each job has exactly one home:

  recv.py      `until(poll, timeout_s)`: the receive-until-deadline loop every wait is built on;
               `collect` / `recv_match_until` / `wait_ack` for pymavlink connections.
  rates.py     `rate_hz`: a message rate from the unit's own time stamps (never the wall clock).
  fakeunit.py  `Rig`: a whole unit on a FakeClock, run for simulated seconds (the fake-clock runner),
               and `MemLink`, the one in-memory link (pure unit tests only: no network behaviour).
  unit.py      `running_unit`: the real service on real sockets in a thread; ground-station helpers.
  mavproxy.py  `MavProxy`: the one MAVProxy console wrapper (found in the running interpreter's env).
  signer.py    an independent MAVLink 2 framer/signer/verifier written from the devguide.
  rawpeer.py   a raw UDP peer that sends hand-built frames and reads whole datagrams.
  loadgen.py   ground stations that watch ATTITUDE, and a flooder.
  fuzzgen.py   seeded generators of hostile input and the in-process fuzz target.
  data.py      where the reference data is (found from the repository root); skip or fail in CI.
"""
