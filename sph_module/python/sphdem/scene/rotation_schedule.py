"""Rotation schedule of the mixer's blades (Table 3) and of any scene's turning wall: at rest until start_time, then a linear ramp of the angular velocity
to omega over ramp_time, constant until stop_time (if any), then at rest. Both sides evaluate these same
functions: the DEM sets YADE's RotationEngine to omega at the middle of each step, whose rotation per
step is then exactly the integral below (the midpoint rule is exact on each linear piece), and the
liquid places its blade walls at angle(t)."""
from __future__ import annotations

import math


class BladeSchedule:
    def __init__(self, omega: float, ramp_time: float, start_time: float, stop_time: float | None = None,
                 initial_angle: float = 0.0):
        self.omega = float(omega)            # final angular velocity [rad/s], + = counter-clockwise from above
        self.ramp_time = float(ramp_time)    # [s]
        self.start_time = float(start_time)  # [s]
        self.stop_time = None if stop_time is None else float(stop_time)
        self.initial_angle = float(initial_angle)  # [rad]

    @classmethod
    def from_scene(cls, mixer: dict) -> "BladeSchedule":
        return cls(mixer["omega"], mixer["ramp_time"], mixer["start_time"], mixer["stop_time"],
                   math.radians(mixer["initial_angle_deg"]))

    def _running_omega(self, s: float) -> float:
        """omega at time s after the start, ignoring the stop."""
        if s <= 0:
            return 0.0
        if self.ramp_time > 0 and s < self.ramp_time:
            return self.omega * s / self.ramp_time
        return self.omega

    def _running_angle(self, s: float) -> float:
        """Angle turned by time s after the start, ignoring the stop [rad]."""
        if s <= 0:
            return 0.0
        if self.ramp_time > 0 and s < self.ramp_time:
            return 0.5 * self.omega * s * s / self.ramp_time
        return 0.5 * self.omega * self.ramp_time + self.omega * (s - self.ramp_time)

    def angular_velocity(self, t: float) -> float:
        """[rad/s] at time t [s]."""
        if self.stop_time is not None and t >= self.stop_time:
            return 0.0
        return self._running_omega(t - self.start_time)

    def angle(self, t: float) -> float:
        """Blade angle [rad] at time t [s]: initial angle + integral of angular_velocity."""
        if self.stop_time is not None and t >= self.stop_time:
            t = self.stop_time
        return self.initial_angle + self._running_angle(t - self.start_time)

    def tip_speed(self, radius: float) -> float:
        return abs(self.omega) * radius
