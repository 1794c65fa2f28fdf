"""The running unit: board, filter, parameters and links composed into one event loop.

service (the loop: select on every link, sample, send), sampler (board → calibration → filter),
health and sensor_faults (SYS_STATUS bits, back-off, stuck/saturated checks), settings (the pure
parameter ⇄ model/filter mapping) and live (keeping a running unit in step with it), calibration/
(every calibration as the command flows ground stations speak), compose (`build_unit`, the
composition root).

May import `mavlink.protocol`, `ahrs`, `params` and itself; never `mavlink.tools` or `mavlink.cli`.
"""
