"""Searches for a hole on the surface around an aim point, as desired sliding velocities (m/s, base frame): a
spiral (a field over the tip position) and a per-axis raster (the tip position and its velocity). Where to slide
next depends only on what a policy observes, never on a timer, so a policy that sees the pose can predict it."""

from dataclasses import dataclass

import numpy as np


@dataclass
class SpiralSearchParams:
    """An Archimedean spiral around the aim point, outwards to a ring (m, m/s)."""

    speed_m_s: float = 0.004  # tangential sliding speed on the surface
    pitch_m: float = 0.0005  # radial growth per turn: below the width over which the peg drops in
    max_radius_m: float = 0.0035  # the ring the spiral ends on (3.5 x the aim noise: 99.8 % of aims inside)
    ring_gain_1_s: float = 5.0  # radial speed per metre outside the ring, back onto it (1/s)
    centre_radius_m: float = 0.0001  # within this of the aim point, leave it along +x (the field has no angle there)


def spiral_search_velocity(offset_xy_m: np.ndarray, p: SpiralSearchParams) -> np.ndarray:
    """Desired sliding velocity (2,) (m/s, base frame) of the tip at `offset_xy_m` (2,) from the aim point: counter-
    clockwise at `speed_m_s`, drifting outwards by `pitch_m` per turn until `max_radius_m`, then along that ring."""
    radius = float(np.linalg.norm(offset_xy_m))
    if radius < p.centre_radius_m:
        return np.array([p.speed_m_s, 0.0])
    radial = offset_xy_m / radius
    tangential = np.array([-radial[1], radial[0]])
    if radius < p.max_radius_m:
        radial_speed = min(p.speed_m_s, p.pitch_m * p.speed_m_s / (2.0 * np.pi * radius))
    else:
        radial_speed = -p.ring_gain_1_s * (radius - p.max_radius_m)
    return p.speed_m_s * tangential + radial_speed * radial


@dataclass
class RasterSearchParams:
    """A sweep back and forth along each of the hole's axes independently, within a square around the aim point
    (m, m/s). Without force feedback the person cannot tell where a caught peg dips; sweeping both axes at
    different speeds, the peg catches on the hole's edge in one axis and the other sweep carries it over the hole."""

    speed_m_s: tuple[float, float] = (0.004, 0.003)  # along x and y (different: the sweeps do not lock together)
    half_width_m: float = 0.0035  # turn around this far from the aim point (3.5 x the aim noise)
    moving_speed_m_s: float = 0.0005  # slower than this along an axis, the peg is not sweeping: head for the aim


def raster_search_velocity(offset_xy_m: np.ndarray, velocity_xy_m_s: np.ndarray, p: RasterSearchParams) -> np.ndarray:
    """Desired sliding velocity (2,) (m/s, base frame, whose x and y are the hole's axes here) of the tip at
    `offset_xy_m` (2,) from the aim point, moving at `velocity_xy_m_s` (2,): on each axis keep going the way the
    tip moves until past the half width, then turn; an axis at rest heads towards the aim point."""
    desired = np.zeros(2)
    for axis in range(2):
        offset, moving = offset_xy_m[axis], velocity_xy_m_s[axis]
        heading = np.sign(moving) if abs(moving) > p.moving_speed_m_s else -np.sign(offset) or 1.0
        if offset > p.half_width_m:
            heading = -1.0
        elif offset < -p.half_width_m:
            heading = 1.0
        desired[axis] = heading * p.speed_m_s[axis]
    return desired
