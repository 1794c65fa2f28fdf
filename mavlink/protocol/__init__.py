"""MAVLink on the wire: what any MAVLink component needs, with no knowledge of a running unit.

codec (the MAVLink 2 dialect as a pure encoder/decoder), links (udpout/udpin/tcpin/serial bytes),
signing, targeting (which inbound messages are for us), identity (HEARTBEAT and AUTOPILOT_VERSION
fields), commands (COMMAND_LONG/INT → one COMMAND_ACK), param_protocol and param_client,
stream_control and streams, statustext, telemetry encoders, connect (what ground stations request
on connecting), ftp, budget (a serial link's bytes), tlog (telemetry logs).

May import `ahrs` (types and quaternions only), `params` and itself; never `mavlink.unit`,
`mavlink.tools` or `mavlink.cli`.
"""
