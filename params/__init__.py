"""minimu-ahrs parameters: one typed table, a registry of live values, and their storage.

Imports neither `ahrs` nor `mavlink`.
"""
