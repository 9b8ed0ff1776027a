"""Environment configuration and the per-episode draw of disturbance, reference and start state.

Scenarios (``scenario=`` of the environment):

- ``"random"`` (the default): every episode draws slip, angular slip, wind, reference shape and
  phase, and start offset from the ranges of :class:`~wmr_gym.disturbances.DisturbanceRanges`,
  :class:`~wmr_gym.trajectories.ReferenceRanges` and :class:`WMRConfig`, disturbances scaled by
  ``difficulty``.
- ``"paper"``: section IV exactly, deterministic: k_t = k_s = 0.3, omega_s = 2 rad/s,
  p_x = p_y = 3 cos(2 t) (eq. 39), circle x_r = cos t, y_r = sin t (eq. 40), start on the reference
  at (1, 0, pi/2) with last applied (v, omega) = (1, 1).
- ``"nominal"``: the paper's reference and start with no slip and no wind.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from functools import cached_property
from typing import Any

import numpy as np

from wmr_gym import disturbances, stressors, trajectories
from wmr_gym.actions import ACTION_SCALES
from wmr_gym.bounds import ObservationLimits, observation_limits
from wmr_gym.disturbances import ANGULAR_SLIP_LIMIT, MAX_DIFFICULTY, SLIP_RATIO_LIMIT, Disturbance, DisturbanceRanges
from wmr_gym.dynamics import RobotGeometry
from wmr_gym.reward import RewardWeights
from wmr_gym.sampling import UniformDraws
from wmr_gym.stressors import StressorLevels, Stressors
from wmr_gym.trajectories import TRAJECTORIES, Reference, ReferenceRanges
from wmr_gym.validation import ArgumentTypeError, check_choice, check_integer, check_real, check_real_array

SCENARIOS = ("random", "paper", "nominal")

RESET_OPTIONS = ("scenario", "difficulty", "trajectory", "k_t", "k_s", "omega_s", "initial_pose", "initial_action")
"""Keys ``reset(options=...)`` accepts; each overrides that part of the episode's draw."""

LIMITS = {
    "difficulty": (0.0, MAX_DIFFICULTY),
    "dt": (1e-4, 1.0),  # s: 10 kHz to 1 Hz control
    "max_position_error": (0.0, 1e4),  # m, exclusive low
    "initial_position_offset": (0.0, 100.0),  # m
    "initial_heading_offset": (0.0, math.pi),  # rad
    "standing_start_probability": (0.0, 1.0),
}
"""Accepted [low, high] of WMRConfig's real-valued fields (``max_position_error`` must be > 0)."""
DEFAULT_MAX_EPISODE_STEPS = 1000
"""The default horizon: 10 s at dt = 0.01 s."""
MAX_EPISODE_STEPS_LIMIT = 10**7
"""Largest ``max_episode_steps``."""
POSITION_LIMIT = 1e6
"""Largest |x|, |y| [m] of ``reset(options={"initial_pose": ...})``."""
HEADING_LIMIT = 2.0 * math.pi
"""Largest |theta| [rad] of ``reset(options={"initial_pose": ...})`` (either convention, [0, 2 pi) or (-pi, pi])."""

START_DRAWS = 4
EPISODE_DRAWS = disturbances.SAMPLE_DRAWS + trajectories.SAMPLE_DRAWS + START_DRAWS
"""Uniform numbers one episode without stressors consumes (``WMRConfig.episode_draws`` with them)."""


@dataclass(frozen=True)
class WMRConfig:
    """Every constructor argument of WMRSlip-v0 (single and vector), validated.

    scenario: one of SCENARIOS. difficulty: scales the random disturbance ranges, 0 = nominal,
    1 = paper level, > 1 beyond. trajectories: reference shapes the random scenario draws from.
    dt [s]: control period, action held over it. max_episode_steps: truncation (None: none, a
    wrapper truncates). r, b [m],
    wheel_speed_limit [rad/s]: see RobotGeometry. max_position_error [m]: termination bound on
    |p - p_r|; 10 m lets every classical baseline finish the paper scenario (bsmc-kinematic, which
    cannot reject a cross wind faster than the reference, strays 5.8 m from it before coming back).
    initial_position_offset [m], initial_heading_offset [rad]: the random start's offset from the
    reference, uniform in a disk and in [-h, h]. standing_start_probability: chance the random
    start has v = omega = 0 instead of the reference's own velocities. stressors:
    :class:`~wmr_gym.stressors.StressorLevels`, all off by default; the environment takes each as an
    argument of its own (position_noise [m], heading_noise [rad], velocity_noise [m/s], latency
    [control periods], actuator_lag [s], model_mismatch [-]), or all as ``stressors={...}``.
    action_scale: ``"physical"`` (v [m/s], omega [rad/s]) or ``"normalized"`` ([-1, 1]^2 mapped
    linearly onto the physical box, :mod:`wmr_gym.actions`).

    Limits (:data:`LIMITS`; beyond them the physics leaves any robot's scale, and the extremes that
    overflowed float arithmetic are out of reach): difficulty in [0, 10], dt in [1e-4, 1] s,
    max_episode_steps in [1, 10^7] or None, max_position_error in (0, 1e4] m, initial_position_offset in
    [0, 100] m, initial_heading_offset in [0, pi] rad, standing_start_probability in [0, 1]; r, b and
    wheel_speed_limit: :data:`wmr_gym.dynamics.GEOMETRY_LIMITS`; the nested ranges and the stressors: their classes.
    """

    scenario: str = "random"
    difficulty: float = 1.0
    trajectories: tuple[str, ...] = TRAJECTORIES
    dt: float = 0.01
    max_episode_steps: int | None = DEFAULT_MAX_EPISODE_STEPS
    r: float = 0.1
    b: float = 0.15
    wheel_speed_limit: float = 60.0
    max_position_error: float = 10.0
    initial_position_offset: float = 0.2
    initial_heading_offset: float = math.pi / 6
    standing_start_probability: float = 0.25
    disturbance_ranges: DisturbanceRanges = field(default_factory=DisturbanceRanges)
    reference_ranges: ReferenceRanges = field(default_factory=ReferenceRanges)
    reward: RewardWeights = field(default_factory=RewardWeights)
    stressors: StressorLevels = field(default_factory=StressorLevels)
    action_scale: str = "physical"

    @classmethod
    def from_kwargs(cls, **kwargs: Any) -> WMRConfig:
        """Build from environment keyword arguments; nested ranges, reward weights and stressors may be
        dicts, and each stressor may be given as an argument of its own."""
        own = {name: kwargs.pop(name) for name in stressors.STRESSOR_ARGUMENTS if name in kwargs}
        if own and "stressors" in kwargs:
            raise ValueError(f"give the stressors either as stressors={{...}} or one by one ({sorted(own)}), not both")
        if own:
            kwargs["stressors"] = own
        accepted = {f.name for f in fields(cls)}
        unknown = sorted(set(kwargs) - accepted)
        if unknown:
            raise ValueError(f"unknown argument(s) {unknown}; accepted: {sorted(accepted | set(stressors.STRESSOR_ARGUMENTS))}")
        for name, kind in NESTED.items():
            if isinstance(kwargs.get(name), dict):
                try:
                    kwargs[name] = kind(**kwargs[name])
                except TypeError as error:
                    if isinstance(error, ArgumentTypeError):
                        raise
                    raise ValueError(f"{name}: {error}; accepted keys: {[f.name for f in fields(kind)]}") from None
        if isinstance(kwargs.get("trajectories"), (list, np.ndarray)):
            kwargs["trajectories"] = tuple(kwargs["trajectories"])
        return cls(**kwargs)

    def __post_init__(self) -> None:
        """Check every field (ValueError naming it and its accepted values) and store numbers as
        Python floats and ints, whatever numeric type they came as (the single env computes on floats)."""
        check_choice("scenario", self.scenario, SCENARIOS)
        check_choice("action_scale", self.action_scale, ACTION_SCALES)
        if not isinstance(self.trajectories, tuple) or not self.trajectories:
            raise ArgumentTypeError(f"trajectories must be a non-empty sequence of names from {TRAJECTORIES}, got {self.trajectories!r}")
        for name in self.trajectories:
            check_choice("trajectories", name, TRAJECTORIES)
        for name, (low, high) in LIMITS.items():
            object.__setattr__(self, name, check_real(name, getattr(self, name), low, high, low_open=name == "max_position_error"))
        if self.max_episode_steps is not None:  # None: the env never truncates (a TimeLimit wrapper does)
            steps = check_integer("max_episode_steps", self.max_episode_steps, 1, MAX_EPISODE_STEPS_LIMIT)
            object.__setattr__(self, "max_episode_steps", steps)
        for name, kind in NESTED.items():
            if not isinstance(getattr(self, name), kind):
                value = getattr(self, name)
                raise ArgumentTypeError(f"{name} must be a dict of {kind.__name__}'s fields or a {kind.__name__}, got {value!r}")
        geometry = self.geometry  # validates them (RobotGeometry), built once and cached
        for name in ("r", "b", "wheel_speed_limit"):
            object.__setattr__(self, name, getattr(geometry, name))

    @cached_property
    def episode_draws(self) -> int:
        """Uniform numbers one episode consumes from its robot's generator (the same count every episode)."""
        return EPISODE_DRAWS + (stressors.SAMPLE_DRAWS if self.stressors.active else 0)

    @cached_property
    def geometry(self) -> RobotGeometry:
        return RobotGeometry(self.r, self.b, self.wheel_speed_limit)

    @cached_property
    def observation_limits(self) -> ObservationLimits:
        """Bounds of the observation entries over every episode of this configuration (:mod:`wmr_gym.bounds`)."""
        return observation_limits(self)


NESTED = {"disturbance_ranges": DisturbanceRanges, "reference_ranges": ReferenceRanges, "reward": RewardWeights,
          "stressors": StressorLevels}
"""WMRConfig's fields that are dataclasses of their own (given as dicts of their fields)."""


def check_reset_options(config: WMRConfig, options: Any) -> dict[str, Any]:
    """``reset(options=...)`` checked in full before anything changes: a dict (or None) of
    :data:`RESET_OPTIONS`, each value of the right type and within its limits (ValueError or
    ArgumentTypeError naming the option). Returns the options with numbers as floats."""
    if options is None:
        return {}
    if not isinstance(options, dict):
        raise ArgumentTypeError(f"reset options must be a dict (or None), got {type(options).__name__} {options!r}")
    unknown = sorted(repr(key) for key in options if key not in RESET_OPTIONS)
    if unknown:
        raise ValueError(f"unknown reset option(s) {', '.join(unknown)}; accepted: {list(RESET_OPTIONS)}")
    checked = dict(options)
    if "scenario" in options:
        check_choice("reset option scenario", options["scenario"], SCENARIOS)
    if options.get("trajectory") is not None:
        check_choice("reset option trajectory", options["trajectory"], TRAJECTORIES)
    if "difficulty" in options:
        checked["difficulty"] = check_real("reset option difficulty", options["difficulty"], *LIMITS["difficulty"])
    for name, limit in (("k_t", SLIP_RATIO_LIMIT), ("k_s", SLIP_RATIO_LIMIT), ("omega_s", ANGULAR_SLIP_LIMIT)):
        if name in options:
            checked[name] = check_real(f"reset option {name}", options[name], -limit, limit)
    if "initial_pose" in options:
        pose = check_real_array("reset option initial_pose (x, y, theta)", options["initial_pose"], (3,))
        if np.abs(pose[:2]).max() > POSITION_LIMIT or abs(pose[2]) > HEADING_LIMIT:
            limits = f"|x|, |y| <= {POSITION_LIMIT:g} m and |theta| <= 2 pi"
            raise ValueError(f"reset option initial_pose must have {limits}, got {pose.tolist()}")
        checked["initial_pose"] = pose
    if "initial_action" in options:
        action = check_real_array("reset option initial_action (v, omega)", options["initial_action"], (2,))
        geometry = config.geometry
        if abs(action[0]) > geometry.max_speed or abs(action[1]) > geometry.max_turn_rate:
            raise ValueError(f"reset option initial_action must lie in the action box |v| <= {geometry.max_speed:g} m/s, "
                             f"|omega| <= {geometry.max_turn_rate:g} rad/s, got {action.tolist()}")  # fmt: skip
        checked["initial_action"] = action
    return checked



@dataclass
class EpisodeStart:
    """What one reset draws for n robots: arrays of shape (n,) (per-component fields (K, n))."""

    disturbance: Disturbance
    reference: Reference
    x: np.ndarray
    y: np.ndarray
    theta: np.ndarray
    v: np.ndarray
    omega: np.ndarray
    stressors: Stressors


def draw_episodes(config: WMRConfig, block: np.ndarray, options: dict[str, Any] | None = None) -> EpisodeStart:
    """The episodes of n robots from their (n, config.episode_draws) block of uniform numbers.

    Every scenario consumes the whole block, so a robot's generator advances the same way whatever
    the scenario; ``"paper"`` and ``"nominal"`` then ignore it. ``options`` are those returned by
    :func:`check_reset_options`.
    """
    options = options or {}
    if "scenario" in options or "difficulty" in options or "trajectory" in options:
        trajectory = options.get("trajectory")
        config = replace(
            config,
            scenario=options.get("scenario", config.scenario),
            difficulty=options.get("difficulty", config.difficulty),
            trajectories=config.trajectories if trajectory is None else (trajectory,),
        )
    n = block.shape[0]
    draws = UniformDraws(block)
    disturbance = disturbances.sample(draws, config.difficulty, config.disturbance_ranges)
    reference = trajectories.sample(draws, config.trajectories, config.reference_ranges)
    offset = config.initial_position_offset * np.sqrt(draws.uniform(0.0, 1.0))
    offset_angle = draws.uniform(0.0, 2.0 * np.pi)
    heading_offset = draws.uniform(-config.initial_heading_offset, config.initial_heading_offset)
    standing = draws.uniform(0.0, 1.0) < config.standing_start_probability
    stressed = stressors.sample(draws, n, config.stressors, config.dt, randomized=config.scenario == "random")
    if config.scenario != "random":
        disturbance = disturbances.paper(n) if config.scenario == "paper" else disturbances.nominal(n)
        reference = trajectories.paper(n)
        offset = heading_offset = np.zeros(n)
        standing = np.zeros(n, dtype=bool)
    for name in ("k_t", "k_s", "omega_s"):
        if name in options:
            setattr(disturbance, name, np.full(n, options[name]))
    px, py, vx, vy, ax, ay = reference.evaluate(np.zeros(n))
    speed = np.hypot(vx, vy)
    start = EpisodeStart(
        disturbance=disturbance,
        reference=reference,
        x=px + offset * np.cos(offset_angle),
        y=py + offset * np.sin(offset_angle),
        theta=np.arctan2(vy, vx) + heading_offset,
        v=np.where(standing, 0.0, speed),
        omega=np.where(standing, 0.0, (vx * ay - vy * ax) / np.maximum(speed, 1e-12) ** 2),  # eq. 11
        stressors=stressed,
    )
    for key, names in (("initial_pose", ("x", "y", "theta")), ("initial_action", ("v", "omega"))):
        if key in options:
            for name, value in zip(names, options[key], strict=True):
                setattr(start, name, np.full(n, value))
    return start
