"""Guidance and control laws of the flight computer (sections IV, VII.a)."""
