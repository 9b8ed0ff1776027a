"""The default environment is bit-identical to the one before the stressors (issue 14).

``tests/data/default_env_digests.json`` holds SHA-256 digests of the observations, rewards,
episode ends and info arrays of seeded episodes under a fixed open-loop action sequence, for the
single env in each scenario (with the unseeded next episode, so the generator's stream is covered
too) and for the vector env through autoresets; the ``checks/`` digests (a perturbed STSMC in the loop,
reset options, short vector episodes) were first written before every input was checked at the door
(issue 12), so valid input gives the same bits as before the checks. They were written by the code of main without any
stressor (first at commit 0d3c5b8, and again at 8c8797a, whose phasors changed the round-off: the
code of main run with this file, ``python tests/test_default_digests.py --write``); every stressor
at zero must reproduce them bit for bit. Digests of floating-point results are specific to the
platform's libm: they were written on x86_64 Linux, numpy 2.4.6.
"""

import hashlib
import json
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

DIGESTS = Path(__file__).parent / "data" / "default_env_digests.json"
SEEDS = (0, 1, 2)
STEPS = 1000


def actions_at(k: int, n: int) -> np.ndarray:
    """(n, 2) open-loop commands, varied, through zero, and beyond the wheel limits now and then."""
    i = np.arange(n)
    v = 1.0 + np.sin(0.02 * k + i) + (5.0 if k % 97 == 0 else 0.0)
    omega = 1.5 * np.cos(0.05 * k - i) + (30.0 if k % 89 == 0 else 0.0)
    return np.stack((v, omega), axis=1)


def _update(digest, observation, reward, terminated, truncated, info) -> None:
    digest.update(np.ascontiguousarray(observation, dtype=np.float32).tobytes())
    digest.update(np.asarray(reward, dtype=np.float64).tobytes())
    digest.update(np.asarray((terminated, truncated), dtype=bool).tobytes())
    flat = {**{k: v for k, v in info.items() if k != "disturbance"}, **{f"disturbance.{k}": v for k, v in info["disturbance"].items()}}
    for key in sorted(flat):
        digest.update(key.encode())
        digest.update(np.asarray(flat[key], dtype=np.float64 if not key.startswith("_") else bool).tobytes())


def single_digest(scenario: str, seed: int, **kwargs) -> str:
    env = gym.make("WMRSlip-v0", scenario=scenario, **kwargs)
    digest = hashlib.sha256()
    for episode_seed in (seed, None):  # the seeded episode, then the generator's next one
        observation, info = env.reset(seed=episode_seed)
        _update(digest, observation, 0.0, False, False, info)
        for k in range(STEPS if episode_seed is not None else 200):
            observation, reward, terminated, truncated, info = env.step(actions_at(k, 1)[0])
            _update(digest, observation, reward, terminated, truncated, info)
            if terminated or truncated:
                break
    return digest.hexdigest()


def closed_loop_digest(scenario: str, seed: int, **kwargs) -> str:
    """FSMC in the loop for a whole episode: the states a tracking controller visits."""
    from wmr_baselines import make_agent

    env, agent = gym.make("WMRSlip-v0", scenario=scenario, **kwargs), make_agent("fsmc")
    digest = hashlib.sha256()
    observation, info = env.reset(seed=seed)
    _update(digest, observation, 0.0, False, False, info)
    for _ in range(STEPS):
        observation, reward, terminated, truncated, info = env.step(agent.predict(observation)[0])
        _update(digest, observation, reward, terminated, truncated, info)
        if terminated or truncated:
            break
    return digest.hexdigest()


def vector_digest(**kwargs) -> str:
    env = WMRSlipVectorEnv(num_envs=4, max_position_error=3.0, **kwargs)
    digest = hashlib.sha256()
    observation, info = env.reset(seed=list(SEEDS) + [7])
    _update(digest, observation, np.zeros(4), np.zeros(4, bool), np.zeros(4, bool), info)
    for k in range(1100):
        observation, reward, terminated, truncated, info = env.step(actions_at(k, 4))
        _update(digest, observation, reward, terminated, truncated, info)
    return digest.hexdigest()


def perturbed_stsmc_digest(kwargs: dict, seeds, options: dict | None = None) -> str:
    """STSMC with a sinusoidal perturbation added, episodes of the given seeds (and reset options): the
    observations, rewards, ends and poses (the check that argument checks changed no valid episode, issue 12)."""
    from wmr_baselines import make_agent

    digest, agent, env = hashlib.sha256(), make_agent("stsmc"), WMRSlipEnv(**kwargs)
    for seed in seeds:
        obs, info = env.reset(seed=seed, options=options)
        digest.update(obs.tobytes())
        digest.update(info["pose"].tobytes())
        state, start = None, True
        for k in range(1000):
            action, state = agent.predict(obs, state=state, episode_start=start)
            start = False
            action = action + np.array([0.3 * math.sin(0.1 * k), 0.5 * math.cos(0.07 * k)], dtype=np.float32)
            obs, reward, terminated, truncated, info = env.step(action)
            for part in (obs.tobytes(), np.float64(reward).tobytes(), bytes([terminated, truncated]), info["pose"].tobytes()):
                digest.update(part)
            if terminated or truncated:
                break
    return digest.hexdigest()


def smooth_vector_digest(kwargs: dict, seeds) -> str:
    """The vector env under smooth open-loop commands (``actions_at`` without its spikes) through autoresets."""
    digest, env = hashlib.sha256(), WMRSlipVectorEnv(num_envs=len(seeds), **kwargs)
    obs, _ = env.reset(seed=seeds)
    digest.update(obs.tobytes())
    i = np.arange(len(seeds))
    for k in range(1100):
        obs, reward, terminated, truncated, _ = env.step(np.stack((1.0 + np.sin(0.02 * k + i), 1.5 * np.cos(0.05 * k - i)), axis=1))
        for part in (obs, reward, terminated, truncated):
            digest.update(part.tobytes())
    return digest.hexdigest()


CHECKED_OPTIONS = {"trajectory": "figure8", "k_t": 0.1, "k_s": -0.2, "omega_s": 0.5, "initial_pose": (0.1, 0.2, 0.3),
                   "initial_action": (0.5, 0.1)}  # fmt: skip


def all_digests(**kwargs) -> dict[str, str]:
    digests = {f"single/{scenario}/{seed}": single_digest(scenario, seed, **kwargs) for scenario in wmr_gym.SCENARIOS for seed in SEEDS}
    for scenario in ("random", "paper"):
        digests.update({f"fsmc/{scenario}/{seed}": closed_loop_digest(scenario, seed, **kwargs) for seed in SEEDS[:2]})
    digests["vector/random"] = vector_digest(**kwargs)
    digests.update({
        "checks/random": perturbed_stsmc_digest(kwargs, range(5)),
        "checks/random_d2": perturbed_stsmc_digest({"difficulty": 2.0, **kwargs}, [7, 8]),
        "checks/paper": perturbed_stsmc_digest({"scenario": "paper", **kwargs}, [0]),
        "checks/nominal": perturbed_stsmc_digest({"scenario": "nominal", **kwargs}, [0]),
        "checks/options": perturbed_stsmc_digest(kwargs, [3], options=CHECKED_OPTIONS),
        "checks/vector": smooth_vector_digest(kwargs, [11, 12, 40, 99]),
        "checks/vector_short": smooth_vector_digest({"max_position_error": 1.5, "max_episode_steps": 300, **kwargs}, [1, 2, 3]),
    })  # fmt: skip
    return digests


ZERO_STRESSORS = dict.fromkeys(STRESSOR_ARGUMENTS, 0)
"""Every stressor argument at zero, given explicitly."""


@pytest.mark.parametrize("kwargs", [{}, ZERO_STRESSORS], ids=["defaults", "stressors-zero"])
def test_default_env_is_bit_identical_to_before_the_stressors(kwargs):
    assert all_digests(**kwargs) == json.loads(DIGESTS.read_text())


if __name__ == "__main__" and sys.argv[1:] == ["--write"]:
    DIGESTS.write_text(json.dumps(all_digests(), indent=1, sort_keys=True) + "\n")
