"""minimu-ahrs MAVLink side: codec, links, telemetry, protocols, the service and the CLI.

Depends on `ahrs` and `params`; neither of them imports this package.
"""
