"""minimu-ahrs sensor side: bus seam, drivers, simulator, calibration and fusion.

Nothing here imports `mavlink` or `params`, and nothing here does network I/O or runs threads.
"""
