"""Per-episode tracking and effort metrics of the benchmark, and their 95% confidence intervals.

One episode is sampled at t_k = k dt, k = 0..K: k = 0 is the reset, k >= 1 the state after the
k-th control period. K is the number of periods run, at most the horizon H (``max_episode_steps``),
so t_f = H dt. The metrics (``episode_metrics``):

- ``iae_x``, ``iae_y`` (eq. 42): IAE_i = integral_0^t_f |e_i(t)| dt with e_1 = x - x_r,
  e_2 = y - y_r, by the trapezoidal rule on the samples (exact for errors linear between samples,
  so for a constant and for a ramp). ``iae`` = IAE_x + IAE_y: Table I gives one IAE per controller.
- Divergence rule: an episode terminated before the horizon (|e| > max_position_error) must not score
  less for ending early, so each |e_i| is held at its last value from t_K to t_f (``hold_to_horizon``)
  before integrating; the episode is flagged ``diverged``.
- ``p_avg`` (eq. 42, second part): P_avg = 1/N sum_{k=1}^N |u(k)|^2 = 1/N sum (u_1(k)^2 + u_2(k)^2)
  with u = (u_r1, u_r2) = (v', omega) the inputs of the extended system (eq. 12):
  v'(k) = (v_k - v_{k-1}) / dt the rate of the applied forward speed and omega(k) the applied turn
  rate over period k; N = K (a diverged episode's effort is the mean over the periods it ran).
- ``wheel_effort``: 1/N sum_k (omega_r(k)^2 + omega_l(k)^2) / 2, the mean squared wheel speed [rad^2/s^2].
- ``chattering``: 1/(N dt) sum_k (|v_k - v_{k-1}| + |omega_k - omega_{k-1}|), the mean absolute change of
  the applied commands per second (m/s + rad/s, per s): zero for constant commands, large for
  bang-bang switching.
- ``max_error``: max_k |e(k)|, |e| = sqrt(e_1^2 + e_2^2) [m].
- ``rms_error_last_half``: sqrt(mean of |e(k)|^2 over the samples with t_k >= t_f / 2), the steady
  tracking error [m] (held errors included for a diverged episode).

Confidence intervals (``mean_ci``): BCa bootstrap of the mean over episodes (``scipy.stats.bootstrap``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

METRICS = ("iae_x", "iae_y", "iae", "p_avg", "wheel_effort", "chattering", "max_error", "rms_error_last_half")
"""Names of the per-episode metrics, in report order."""


@dataclass(frozen=True)
class EpisodeTrace:
    """One episode's samples, k = 0..K (K >= 1 periods run).

    error: (K+1, 2) position error e = p - p_r [m]; applied: (K+1, 2) applied (v, omega) over the
    period ending at t_k (row 0: the last action before the episode) [m/s, rad/s]; wheel_speeds:
    (K+1, 2) (omega_r, omega_l) [rad/s]; dt [s]; horizon: H, the periods of a full episode;
    terminated: the episode ended by divergence.
    """

    error: np.ndarray
    applied: np.ndarray
    wheel_speeds: np.ndarray
    dt: float
    horizon: int
    terminated: bool

    def __post_init__(self) -> None:
        steps = len(self.error) - 1
        for name in ("error", "applied", "wheel_speeds"):
            value = np.asarray(getattr(self, name), dtype=np.float64)
            if value.ndim != 2 or value.shape[1] != 2 or len(value) != steps + 1:
                raise ValueError(f"{name} must have shape (K+1, 2) with K = {steps}, got {value.shape}")
            if not np.isfinite(value).all():
                raise ValueError(f"{name} must be finite; got NaN or inf")
            object.__setattr__(self, name, value)
        if steps < 1:
            raise ValueError(f"error must hold at least 2 samples (K >= 1), got {steps + 1}")
        if not (isinstance(self.dt, (int, float)) and math.isfinite(self.dt) and self.dt > 0):
            raise ValueError(f"dt must be a positive finite number, got {self.dt!r}")
        if not isinstance(self.horizon, (int, np.integer)) or self.horizon < steps:
            raise ValueError(f"horizon must be an integer >= the {steps} periods run, got {self.horizon!r}")

    @property
    def steps(self) -> int:
        """K, the control periods run."""
        return len(self.error) - 1


def hold_to_horizon(error: np.ndarray, horizon: int) -> np.ndarray:
    """(horizon+1, 2): the errors (K+1, 2) with the last row repeated up to k = horizon (divergence rule)."""
    missing = horizon + 1 - len(error)
    if missing < 0:
        raise ValueError(f"horizon must be >= {len(error) - 1} (the periods run), got {horizon}")
    return np.concatenate((error, np.repeat(error[-1:], missing, axis=0)))


def integral_absolute_error(error: np.ndarray, dt: float) -> np.ndarray:
    """(IAE_x, IAE_y) of eq. 42: the trapezoidal integral of |e_i| over samples (K+1, 2) spaced dt."""
    magnitude = np.abs(error)
    return dt * (magnitude[1:] + magnitude[:-1]).sum(axis=0) / 2.0


def average_power_terms(applied: np.ndarray, dt: float) -> tuple[float, float]:
    """The two parts of P_avg (eq. 42): (mean of v'(k)^2, mean of omega(k)^2) over k = 1..N, from the
    applied commands (N+1, 2) (rows v, omega; row 0 the last action before the episode)."""
    v_rate = np.diff(applied[:, 0]) / dt
    return float(np.mean(v_rate**2)), float(np.mean(applied[1:, 1] ** 2))


def average_power(applied: np.ndarray, dt: float) -> float:
    """P_avg of eq. 42: 1/N sum_k u_1(k)^2 + u_2(k)^2 with u = (v', omega) (eq. 12)."""
    return sum(average_power_terms(applied, dt))


def chattering_index(applied: np.ndarray, dt: float) -> float:
    """Mean absolute change per second of the applied commands: sum_k |dv| + |domega| over N dt."""
    change = np.abs(np.diff(applied, axis=0)).sum()
    return float(change / ((len(applied) - 1) * dt))


def episode_metrics(trace: EpisodeTrace) -> dict[str, float | bool | int]:
    """Every metric of :data:`METRICS` (see the module docstring), plus ``diverged`` and ``steps``."""
    held = hold_to_horizon(trace.error, trace.horizon)
    iae_x, iae_y = integral_absolute_error(held, trace.dt)
    distance = np.hypot(held[:, 0], held[:, 1])
    last_half = np.arange(trace.horizon + 1) * 2 >= trace.horizon  # t_k >= t_f / 2
    return {
        "iae_x": float(iae_x),
        "iae_y": float(iae_y),
        "iae": float(iae_x + iae_y),
        "p_avg": average_power(trace.applied, trace.dt),
        "wheel_effort": float(np.mean(trace.wheel_speeds[1:] ** 2)),
        "chattering": chattering_index(trace.applied, trace.dt),
        "max_error": float(distance.max()),
        "rms_error_last_half": float(np.sqrt(np.mean(distance[last_half] ** 2))),
        "diverged": bool(trace.terminated),
        "steps": trace.steps,
    }


def mean_metrics(metrics: Sequence[Mapping[str, float | bool | int]], keys: Sequence[str] = ("iae", "p_avg")) -> dict[str, float]:
    """The mean over episodes of each metric of ``keys``: ``metrics`` one :func:`episode_metrics` dict per episode."""
    if len(metrics) == 0:
        raise ValueError("metrics must hold at least one episode's metrics")
    return {key: float(np.mean([m[key] for m in metrics])) for key in keys}


RESAMPLES = 4000
"""Bootstrap resamples of :func:`mean_ci` (scipy's default is 9999; 4000 keep the default benchmark's
ranking, about 80 intervals of 9 metrics, under a second)."""
RESAMPLED_VALUES_PER_BATCH = 2**21
"""Values (16 MB) the bootstrap resamples, and its jackknife leaves out, at once (scipy's ``batch``):
its memory stays flat in the number of episodes."""


def mean_ci(values, confidence: float = 0.95, resamples: int = RESAMPLES, seed: int = 0):
    """(mean, low, high): the sample mean and its bias-corrected and accelerated (BCa) bootstrap
    confidence interval (Efron and Tibshirani 1993, ch. 14), from ``scipy.stats.bootstrap(method="BCa")``.

    ``values``: n numbers (n,), or n rows of m quantities (n, m) bootstrapped together (the same
    resampled rows for every column; then mean, low and high are arrays (m,)). ``resamples``
    resamples of the n rows with replacement, drawn from ``numpy.random.default_rng(seed)`` (the
    interval is reproducible: the same values and seed give the same interval), in batches of at most
    :data:`RESAMPLED_VALUES_PER_BATCH` values; BCa's acceleration comes from the n jackknife means,
    batched alike. BCa corrects the percentile interval for the bias and the skewness of the mean's
    bootstrap distribution (a skewed metric such as P_avg gets an interval shifted toward its long tail).

    Degenerate samples: BCa is undefined when a column has no spread (n = 1, or all values equal:
    the jackknife means are all equal, so the acceleration is 0 / 0); such a column's interval is the
    point (mean, mean), which is exact for the deterministic scenarios (one episode, nothing to estimate).
    So is a column whose values differ by round-off only, where scipy finds the jackknife degenerate.
    """
    sample = np.asarray(values, dtype=np.float64)
    columns = sample.ndim == 2
    if sample.ndim not in (1, 2) or len(sample) == 0:
        raise ValueError(f"values must be a non-empty sequence (n,) or (n, m), got shape {sample.shape}")
    if not np.isfinite(sample).all():
        raise ValueError("values must be finite; got NaN or inf")
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must be in (0, 1), got {confidence!r}")
    if not isinstance(resamples, int) or resamples < 1:
        raise ValueError(f"resamples must be a positive integer, got {resamples!r}")
    sample = sample if columns else sample[:, None]
    mean = sample.mean(axis=0)
    low, high = mean.copy(), mean.copy()
    spread = sample.min(axis=0) < sample.max(axis=0)
    if spread.any():
        import warnings

        from scipy import stats

        varied = sample[:, spread]
        n, m = varied.shape
        with warnings.catch_warnings(), np.errstate(invalid="ignore", divide="ignore"):  # a spread lost to round-off: below
            warnings.simplefilter("ignore", stats.DegenerateDataWarning)
            result = stats.bootstrap((varied,), np.mean, n_resamples=resamples, batch=max(1, RESAMPLED_VALUES_PER_BATCH // (n * m)),
                                     vectorized=True, axis=0, confidence_level=confidence, method="BCa",
                                     rng=np.random.default_rng(seed))  # fmt: skip
        bounds = np.array(result.confidence_interval)  # (2, m)
        lost = ~np.isfinite(bounds).all(axis=0)  # values equal to round-off: the jackknife means coincide
        bounds[:, lost] = mean[spread][lost]
        low[spread], high[spread] = bounds
    if columns:
        return mean, low, high
    return float(mean[0]), float(low[0]), float(high[0])
