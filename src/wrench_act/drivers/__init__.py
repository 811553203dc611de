"""Drivers for the real hardware: one module per device protocol."""
