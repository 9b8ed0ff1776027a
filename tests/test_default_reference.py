"""The default environment reproduces stored reference runs, on any CPU, with every stressor at zero too.

``tests/data/default_env_reference.npz`` holds the observations, rewards, episode ends and info
arrays of seeded episodes: the single env in each scenario under a fixed open-loop action sequence
(with the unseeded next episode, so the generator's stream is covered too), FSMC in the loop, the
vector env through autoresets, and the ``checks/`` runs (a perturbed STSMC in the loop, reset
options, short vector episodes). They replace SHA-256 digests of the same runs, which pinned the
last bit and so held only on a CPU whose numpy and torch SIMD kernels round as the recording
machine's did. Written by ``python -m tests.test_default_reference --write`` at commit 27ab3a4,
whose output matched those digests (the code of main before any stressor) on the machine they were
written on; regenerate it only for an intended change of the physics.

What is compared, and why it is portable yet sharp (figures: ``python -m tests.cross_path``, the
largest deviation between this CPU's SIMD paths and numpy's baseline path, README "Reproducibility"):

- every step of every run enters two sums per column (the sum, and the sum of absolute values), the
  runs' metrics: relative tolerance ``SUM_RTOL``;
- the first ``DENSE`` steps of each run, stored whole: ``EARLY_RTOL`` (open loop and early closed
  loop, where round-off has had no time to grow);
- every ``EVERY``-th step after them: ``LATE_RTOL`` relative to the run's column scale;
- episode ends and info masks: equal.

Every stressor at zero must give the defaults' arrays bit for bit: both runs happen in one process,
so that comparison is portable.
"""

from __future__ import annotations

import dataclasses
import math
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import wmr_gym  # noqa: F401
from wmr_gym.env import WMRSlipEnv
from wmr_gym.stressors import STRESSOR_ARGUMENTS
from wmr_gym.vector_env import WMRSlipVectorEnv

REFERENCE = Path(__file__).parent / "data" / "default_env_reference.npz"
SEEDS = (0, 1, 2)
STEPS = 1000
DENSE = 20
"""Steps of each run stored whole."""
EVERY = 25
"""Steps between stored samples after the first DENSE."""
EARLY_RTOL = 1e-10
LATE_RTOL = 1e-8
SUM_RTOL = 1e-9
"""Tolerances. Measured between an AVX2 CPU's dispatch and the baseline dispatch (``python
tests/cross_cpu.py``): early 4.3e-15, late 1.5e-14, sums 6.3e-16; between an AVX-512 and an AVX2 CPU the
open-loop vector runs of test_round_off.py differ by 9.3e-14 over 3000 steps. Scaling eq. 23's k_t by
1 + 1e-6 moves them by 6.3e-8, 1.9e-6 and 1.3e-7 (single/random/0; test_a_physics_change_fails)."""


def actions_at(k: int, n: int) -> np.ndarray:
    """(n, 2) open-loop commands, varied, through zero, and beyond the wheel limits now and then."""
    i = np.arange(n)
    v = 1.0 + np.sin(0.02 * k + i) + (5.0 if k % 97 == 0 else 0.0)
    omega = 1.5 * np.cos(0.05 * k - i) + (30.0 if k % 89 == 0 else 0.0)
    return np.stack((v, omega), axis=1)


class Recorder:
    """One run's steps as rows of float64: observation, reward, ends and info (sorted keys, the
    disturbance flattened); the info masks and episode ends are the exact columns."""

    def __init__(self) -> None:
        self.rows: list[np.ndarray] = []
        self.exact: list[np.ndarray] = []

    def add(self, observation, reward, terminated, truncated, info: dict | None = None) -> None:
        values = [np.asarray(observation, dtype=np.float32).astype(np.float64).ravel(), np.asarray(reward, dtype=np.float64).ravel()]
        exact = [np.asarray(terminated, dtype=bool).ravel(), np.asarray(truncated, dtype=bool).ravel()]
        if info is not None:
            flat = {k: v for k, v in info.items() if k != "disturbance"} | {f"disturbance.{k}": v for k, v in info["disturbance"].items()}
            for key in sorted(flat):
                (exact if key.startswith("_") else values).append(np.asarray(flat[key], dtype=np.float64).ravel())
        self.rows.append(np.concatenate(values))
        self.exact.append(np.concatenate(exact))

    def arrays(self) -> dict[str, np.ndarray]:
        rows = np.array(self.rows)
        kept = np.r_[np.arange(min(DENSE, len(rows))), np.arange(DENSE, len(rows), EVERY)]
        return {"steps": rows[kept], "kept": kept, "sum": rows.sum(axis=0), "abs_sum": np.abs(rows).sum(axis=0),
                "exact": np.array(self.exact), "length": np.array(len(rows))}  # fmt: skip


def single_run(scenario: str, seed: int, **kwargs) -> Recorder:
    env, run = gym.make("WMRSlip-v0", scenario=scenario, **kwargs), Recorder()
    for episode_seed in (seed, None):  # the seeded episode, then the generator's next one
        observation, info = env.reset(seed=episode_seed)
        run.add(observation, 0.0, False, False, info)
        for k in range(STEPS if episode_seed is not None else 200):
            observation, reward, terminated, truncated, info = env.step(actions_at(k, 1)[0])
            run.add(observation, reward, terminated, truncated, info)
            if terminated or truncated:
                break
    return run


def closed_loop_run(scenario: str, seed: int, **kwargs) -> Recorder:
    """FSMC in the loop for a whole episode: the states a tracking controller visits."""
    from wmr_baselines import make_agent

    env, agent, run = gym.make("WMRSlip-v0", scenario=scenario, **kwargs), make_agent("fsmc"), Recorder()
    observation, info = env.reset(seed=seed)
    run.add(observation, 0.0, False, False, info)
    for _ in range(STEPS):
        observation, reward, terminated, truncated, info = env.step(agent.predict(observation)[0])
        run.add(observation, reward, terminated, truncated, info)
        if terminated or truncated:
            break
    return run


def vector_run(**kwargs) -> Recorder:
    env, run = WMRSlipVectorEnv(num_envs=4, max_position_error=3.0, **kwargs), Recorder()
    observation, info = env.reset(seed=list(SEEDS) + [7])
    run.add(observation, np.zeros(4), np.zeros(4, bool), np.zeros(4, bool), info)
    for k in range(1100):
        run.add(*env.step(actions_at(k, 4)))
    return run


def perturbed_stsmc_run(kwargs: dict, seeds, options: dict | None = None) -> Recorder:
    """STSMC with a sinusoidal perturbation added, episodes of the given seeds (and reset options):
    the observations, rewards, ends and poses (the check that argument checks changed no valid episode)."""
    from wmr_baselines import make_agent

    run, agent, env = Recorder(), make_agent("stsmc"), WMRSlipEnv(**kwargs)
    for seed in seeds:
        obs, info = env.reset(seed=seed, options=options)
        run.add(obs, 0.0, False, False, info)
        state, start = None, True
        for k in range(1000):
            action, state = agent.predict(obs, state=state, episode_start=start)
            start = False
            action = action + np.array([0.3 * math.sin(0.1 * k), 0.5 * math.cos(0.07 * k)], dtype=np.float32)
            obs, reward, terminated, truncated, info = env.step(action)
            run.add(obs, reward, terminated, truncated, info)
            if terminated or truncated:
                break
    return run


def smooth_vector_run(kwargs: dict, seeds) -> Recorder:
    """The vector env under smooth open-loop commands (``actions_at`` without its spikes) through autoresets."""
    run, env = Recorder(), WMRSlipVectorEnv(num_envs=len(seeds), **kwargs)
    obs, _ = env.reset(seed=seeds)
    run.add(obs, np.zeros(len(seeds)), np.zeros(len(seeds), bool), np.zeros(len(seeds), bool))
    i = np.arange(len(seeds))
    for k in range(1100):
        obs, reward, terminated, truncated, _ = env.step(np.stack((1.0 + np.sin(0.02 * k + i), 1.5 * np.cos(0.05 * k - i)), axis=1))
        run.add(obs, reward, terminated, truncated)
    return run


CHECKED_OPTIONS = {"trajectory": "figure8", "k_t": 0.1, "k_s": -0.2, "omega_s": 0.5, "initial_pose": (0.1, 0.2, 0.3),
                   "initial_action": (0.5, 0.1)}  # fmt: skip


def all_runs(labels: tuple[str, ...] | None = None, **kwargs) -> dict[str, np.ndarray]:
    """The reference runs' arrays (those of ``labels``, or all), keyed ``run/array``."""
    runs = {f"single/{scenario}/{seed}": lambda scenario=scenario, seed=seed: single_run(scenario, seed, **kwargs)
            for scenario in wmr_gym.SCENARIOS for seed in SEEDS}  # fmt: skip
    for scenario in ("random", "paper"):
        runs.update({f"fsmc/{scenario}/{seed}": lambda scenario=scenario, seed=seed: closed_loop_run(scenario, seed, **kwargs)
                     for seed in SEEDS[:2]})  # fmt: skip
    runs.update({
        "vector/random": lambda: vector_run(**kwargs),
        "checks/random": lambda: perturbed_stsmc_run(kwargs, range(5)),
        "checks/random_d2": lambda: perturbed_stsmc_run({"difficulty": 2.0, **kwargs}, [7, 8]),
        "checks/paper": lambda: perturbed_stsmc_run({"scenario": "paper", **kwargs}, [0]),
        "checks/nominal": lambda: perturbed_stsmc_run({"scenario": "nominal", **kwargs}, [0]),
        "checks/options": lambda: perturbed_stsmc_run(kwargs, [3], options=CHECKED_OPTIONS),
        "checks/vector": lambda: smooth_vector_run(kwargs, [11, 12, 40, 99]),
        "checks/vector_short": lambda: smooth_vector_run({"max_position_error": 1.5, "max_episode_steps": 300, **kwargs}, [1, 2, 3]),
    })  # fmt: skip
    return {f"{label}/{key}": value for label in (labels or runs) for key, value in runs[label]().arrays().items()}


def deviations(now: dict[str, np.ndarray], stored) -> dict[str, float]:
    """The largest relative deviation of each compared kind, over every run (0 where they agree).
    Early steps and sums are relative per value (with the column's scale as floor, so a value
    near zero is judged by its column), late steps relative to the column's scale."""
    worst = {"early": 0.0, "late": 0.0, "sum": 0.0}
    for key in now:
        if not key.endswith("/steps"):
            continue
        run = key[: -len("/steps")]
        scale = np.maximum(stored[f"{run}/abs_sum"] / stored[f"{run}/length"], 1e-300)
        early = int(np.sum(stored[f"{run}/kept"] < DENSE))
        diff = np.abs(now[key] - stored[key])
        worst["early"] = max(worst["early"], float(np.max(diff[:early] / np.maximum(np.abs(stored[key][:early]), scale))))
        worst["late"] = max(worst["late"], float(np.max(diff[early:] / scale, initial=0.0)))
        for total in ("sum", "abs_sum"):
            floor = stored[f"{run}/abs_sum"] + 1e-300
            worst["sum"] = max(worst["sum"], float(np.max(np.abs(now[f"{run}/{total}"] - stored[f"{run}/{total}"]) / floor)))
    return worst


def check_against(now: dict[str, np.ndarray], stored) -> None:
    """``now`` (all runs, or some) agrees with the stored reference within the module's tolerances."""
    assert {key.rsplit("/", 1)[0] for key in stored.files} >= {key.rsplit("/", 1)[0] for key in now}
    for key, value in now.items():
        if key.endswith(("/exact", "/kept", "/length")):
            np.testing.assert_array_equal(value, stored[key], err_msg=key)
        else:
            assert value.shape == stored[key].shape, key
    worst = deviations(now, stored)
    assert worst["early"] <= EARLY_RTOL and worst["late"] <= LATE_RTOL and worst["sum"] <= SUM_RTOL, worst


@pytest.fixture(scope="module")
def default_runs() -> dict[str, np.ndarray]:
    return all_runs()


ZERO_STRESSORS = dict.fromkeys(STRESSOR_ARGUMENTS, 0)
"""Every stressor argument at zero, given explicitly."""


@pytest.mark.regression
def test_the_default_env_reproduces_the_stored_reference_runs(default_runs):
    stored = np.load(REFERENCE)
    assert sorted(default_runs) == sorted(stored.files)
    check_against(default_runs, stored)


def _lateral_slip_reversed(step):
    return lambda *args: step(*args[:7], dataclasses.replace(args[7], k_s=-args[7].k_s), *args[8:])


def _longitudinal_slip_scaled(step):
    return lambda *args: step(*args[:7], dataclasses.replace(args[7], k_t=args[7].k_t * (1.0 + 1e-6)), *args[8:])


@pytest.mark.parametrize("change", [_lateral_slip_reversed, _longitudinal_slip_scaled])
def test_a_physics_change_fails_the_comparison(monkeypatch, change):
    """The tolerances keep the test's power: eq. 23's lateral slip with its sign reversed, or the
    longitudinal slip ratio changed by one part in a million, fails it, in open loop and closed loop."""
    from wmr_gym import simulation

    monkeypatch.setattr(simulation, "exact_step", change(simulation.exact_step))
    for label in ("single/random/0", "fsmc/paper/0"):
        with pytest.raises(AssertionError):
            check_against(all_runs((label,)), np.load(REFERENCE))


def test_every_stressor_at_zero_is_bit_identical_to_the_defaults(default_runs):
    zero = all_runs(**ZERO_STRESSORS)
    assert sorted(zero) == sorted(default_runs)
    for key, value in zero.items():
        np.testing.assert_array_equal(value, default_runs[key], err_msg=key)


if __name__ == "__main__" and sys.argv[1:] == ["--write"]:
    np.savez_compressed(REFERENCE, **all_runs())
    print(f"wrote {REFERENCE}")
