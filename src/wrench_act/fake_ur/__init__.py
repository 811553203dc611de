"""A fake UR e-Series controller and its peripherals, served over loopback and backed by the MuJoCo twin."""
