"""Only round-off may change the simulation: observations, rewards and info stay within 1e-9 of
values stored from the code before issue 17's speed-ups (``tests/data/round_off_digest.npz``).

The digest is ``digest()`` run on that code; regenerate it only for an intended change of the
physics: ``.venv/bin/python -m tests.test_round_off``.
"""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import wmr_gym  # noqa: F401
from wmr_gym.vector_env import WMRSlipVectorEnv

DIGEST = Path(__file__).parent / "data" / "round_off_digest.npz"
EVERY = 50
"""Steps between stored samples."""
INFO = ("pose", "ref", "position_error", "applied_action", "wheel_speeds")


def _actions(rng: np.random.Generator, n: int) -> np.ndarray:
    """Moderate commands, so that some episodes run to the horizon and others diverge."""
    return np.stack((rng.uniform(-0.5, 2.5, n), rng.uniform(-3.0, 3.0, n)), axis=1)


def digest() -> dict[str, np.ndarray]:
    """Every EVERY-th step of: 12 vector robots of the random scenario (autoresets included) and 2 of
    the paper scenario for 3000 steps, and one single env of the random scenario for 2500 steps."""
    out: dict[str, list[np.ndarray]] = {}
    for label, kwargs, n, steps in (("random", {}, 12, 3000), ("paper", {"scenario": "paper"}, 2, 3000)):
        env = WMRSlipVectorEnv(num_envs=n, **kwargs)
        rng = np.random.default_rng(17)
        obs, info = env.reset(seed=[100 + i for i in range(n)])
        for k in range(1, steps + 1):
            obs, reward, terminated, truncated, info = env.step(_actions(rng, n))
            if k % EVERY == 0:
                out.setdefault(f"{label}/obs", []).append(obs.astype(np.float64))
                out.setdefault(f"{label}/reward", []).append(reward)
                out.setdefault(f"{label}/ended", []).append(terminated | truncated)
                for key in INFO:
                    out.setdefault(f"{label}/{key}", []).append(info[key])
                out.setdefault(f"{label}/wind", []).append(np.stack((info["disturbance"]["p_x"], info["disturbance"]["p_y"]), axis=1))
    env = gym.make("WMRSlip-v0")
    rng = np.random.default_rng(18)
    env.reset(seed=5)
    for k in range(1, 2501):
        obs, reward, terminated, truncated, info = env.step(_actions(rng, 1)[0])
        if terminated or truncated:
            obs, info = env.reset()
        if k % EVERY == 0:
            out.setdefault("single/obs", []).append(obs.astype(np.float64))
            out.setdefault("single/reward", []).append(np.float64(reward))
            for key in INFO:
                out.setdefault(f"single/{key}", []).append(np.asarray(info[key], dtype=np.float64))
    return {key: np.array(values) for key, values in out.items()}


@pytest.mark.regression
def test_the_simulation_changed_by_round_off_only():
    stored = np.load(DIGEST)
    now = digest()
    assert sorted(now) == sorted(stored.files)
    for key, value in now.items():
        if key.endswith("/ended"):
            np.testing.assert_array_equal(value, stored[key], err_msg=key)
        elif key.endswith("/obs"):  # float32: allow the rounding of a value within 1e-9 to flip by one unit
            np.testing.assert_allclose(value, stored[key], rtol=2.0**-23, atol=1e-9, err_msg=key)
        else:
            np.testing.assert_allclose(value, stored[key], rtol=0.0, atol=1e-9, err_msg=key)


if __name__ == "__main__":
    DIGEST.parent.mkdir(exist_ok=True)
    np.savez_compressed(DIGEST, **digest())
    print(f"wrote {DIGEST}")
