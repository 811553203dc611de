"""MuJoCo digital twin of the bilateral UR5e setup."""
