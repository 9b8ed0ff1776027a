"""Finite bounds of every observation entry, from the configuration's limits (the observation Box).

Each bound is a supremum over every episode the configuration can produce, ``reset(options=...)``
included (slip ratios up to :data:`~wmr_gym.disturbances.SLIP_RATIO_LIMIT`, difficulty up to
:data:`~wmr_gym.disturbances.MAX_DIFFICULTY`, any of the three reference shapes or the paper's
circle), widened by :data:`ROUND_OFF` for the floating-point evaluation:

- reference velocity per axis (eq. 17-18 feedforward): the circle's speed s = R |w| <= max speed;
  the figure eight's A |w| and (B / 2) 2 |w| <= max size * max rate; the random smooth drift s plus
  its wiggles' speed share q s; the paper circle (eq. 40) 1 m/s;
- reference acceleration per axis: the circle's s^2 / R; the figure eight's A w^2 and 2 B w^2; the
  wiggles' sum_j share_j s W_j <= q s max W; the paper circle 1 m/s^2;
- ground velocity per axis (eq. 23): |v| sqrt((1 + |k_t|)^2 + k_s^2) + |p|, with |v| at most
  max_speed (1 + model_mismatch) (the true wheel radius) and the wind per axis at most
  max_wind_speed * MAX_DIFFICULTY (the K components' amplitudes add up to it), or the paper's 3 m/s;
- measurement noise (:mod:`wmr_gym.stressors`): its Box-Muller normals sqrt(-2 ln u) cos(2 pi u')
  with u >= 2^-53 never exceed :data:`NOISE_BOUND` = sqrt(106 ln 2) = 8.57 standard deviations;
- position error: within an episode the true |p - p_r| is at most max_position_error (else the
  episode has terminated) or the random start's initial_position_offset, plus one period's motion
  of robot and reference, plus the position noise: :attr:`ObservationLimits.error`. The observed
  world-frame error is clipped at it per axis, which changes no observation of an episode (only a
  start placed farther off by ``reset(options={"initial_pose": ...})``, or steps after the episode
  ended); the robot-frame error, its rotation, is then within sqrt(2) times it.

Heading cosines and sines lie in [-1, 1]; the applied (v, omega) within the action box (the wheels'
odometry with the nominal r, b never exceeds it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from wmr_gym.disturbances import MAX_DIFFICULTY, SLIP_RATIO_LIMIT, DisturbanceRanges
from wmr_gym.dynamics import RobotGeometry
from wmr_gym.observation import OBS_DIM, Obs
from wmr_gym.stressors import StressorLevels
from wmr_gym.trajectories import ReferenceRanges

NOISE_BOUND = math.sqrt(106.0 * math.log(2.0))
"""Largest |N(0, 1)| the stressors' noise can draw: sqrt(-2 ln 2^-53), Box-Muller at the smallest uniform."""
ROUND_OFF = 1e-6
"""Relative widening of every bound for the floating-point evaluation of the physics."""
PAPER_WIND = 3.0
"""Per-axis wind amplitude of the paper scenario [m/s] (eq. 39)."""
PAPER_REFERENCE = 1.0
"""Per-axis speed [m/s] and acceleration [m/s^2] of the paper's circle (eq. 40)."""


@dataclass(frozen=True)
class ObservationLimits:
    """Per-axis bounds [m, m/s, m/s^2] of the unbounded-looking entries (module docstring)."""

    error: float
    velocity_error: float
    reference_velocity: float
    reference_acceleration: float


class BoundedConfig(Protocol):
    """What the bounds read of a configuration: the fields of ``wmr_gym.scenarios.WMRConfig`` they depend on (that
    module imports this one, so the bounds name the fields, not the class)."""

    dt: float
    max_position_error: float
    initial_position_offset: float
    geometry: RobotGeometry
    reference_ranges: ReferenceRanges
    disturbance_ranges: DisturbanceRanges
    stressors: StressorLevels

    @property
    def observation_limits(self) -> ObservationLimits: ...


def observation_limits(config: BoundedConfig) -> ObservationLimits:
    """The bounds of a ``WMRConfig``'s observations (read ``config.observation_limits``: cached)."""
    ranges, levels, geometry = config.reference_ranges, config.stressors, config.geometry
    speed, share, rate = ranges.speed[1], ranges.wiggle_share, ranges.figure8_rate[1]
    size = ranges.figure8_size[1]
    reference_velocity = max(PAPER_REFERENCE, speed * (1.0 + share), size * rate)
    reference_acceleration = max(PAPER_REFERENCE, speed**2 / ranges.circle_radius[0], 2.0 * size * rate**2,
                                 share * speed * ranges.wiggle_frequency[1])  # fmt: skip
    wind = max(PAPER_WIND, config.disturbance_ranges.max_wind_speed * MAX_DIFFICULTY)
    slip = math.hypot(1.0 + SLIP_RATIO_LIMIT, SLIP_RATIO_LIMIT)
    ground_velocity = geometry.max_speed * (1.0 + levels.model_mismatch) * slip + wind
    motion = config.dt * math.sqrt(2.0) * (ground_velocity + reference_velocity)  # one period, both axes
    error = max(config.max_position_error, config.initial_position_offset) + motion + math.sqrt(2.0) * NOISE_BOUND * levels.position_noise
    widen = 1.0 + ROUND_OFF
    return ObservationLimits(
        error=error * widen,
        velocity_error=(ground_velocity + NOISE_BOUND * levels.velocity_noise + reference_velocity) * widen,
        reference_velocity=reference_velocity * widen,
        reference_acceleration=reference_acceleration * widen,
    )


def observation_bounds(config: BoundedConfig) -> tuple[np.ndarray, np.ndarray]:
    """(low, high) float32 of the observation Box of a ``WMRConfig``: every entry finite."""
    limits: ObservationLimits = config.observation_limits
    geometry = config.geometry
    high = np.empty(OBS_DIM, dtype=np.float64)
    per_entry = {
        (Obs.ERROR_X, Obs.ERROR_Y): limits.error,
        (Obs.VELOCITY_ERROR_X, Obs.VELOCITY_ERROR_Y): limits.velocity_error,
        (Obs.COS_HEADING, Obs.SIN_HEADING, Obs.SIN_HEADING_ERROR, Obs.COS_HEADING_ERROR): 1.0,
        (Obs.REF_VELOCITY_X, Obs.REF_VELOCITY_Y): limits.reference_velocity,
        (Obs.REF_ACCELERATION_X, Obs.REF_ACCELERATION_Y): limits.reference_acceleration,
        (Obs.APPLIED_SPEED,): geometry.max_speed,
        (Obs.APPLIED_TURN_RATE,): geometry.max_turn_rate,
        (Obs.ROBOT_ERROR_X, Obs.ROBOT_ERROR_Y): math.sqrt(2.0) * limits.error,
    }
    for entries, bound in per_entry.items():
        high[list(entries)] = bound
    high32 = high.astype(np.float32)
    high32 = np.where(high32 < high, np.nextafter(high32, np.float32(np.inf)), high32)  # float32 rounded outward
    return -high32, high32
