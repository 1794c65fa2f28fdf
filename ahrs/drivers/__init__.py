"""Chip drivers for the MinIMU-9 family, and board detection (`minimu9`)."""
