"""Periodic evaluation during training on held-out episodes, keeping the best model with its statistics."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback, EvalCallback
from stable_baselines3.common.vec_env import VecEnv

from train.card import statistics_path
from wmr_gym.atomic import replace_atomically

BEST_MODEL = "best_model"


def save_model(model: BaseAlgorithm, model_path: Path) -> None:
    """Write ``model`` and its training env's VecNormalize statistics, each file atomically."""
    replace_atomically(model_path, lambda temporary: model.save(temporary))
    statistics = model.get_vec_normalize_env()
    if statistics is not None:
        replace_atomically(statistics_path(model_path), lambda temporary: statistics.save(str(temporary)))


class SaveBest(BaseCallback):
    """On a new best evaluation: save the model and its statistics as ``model_path``."""

    def __init__(self, model_path: Path) -> None:
        super().__init__()
        self.model_path = Path(model_path)

    def _on_step(self) -> bool:
        save_model(self.model, self.model_path)
        self.parent.saved_best = {
            "model_steps": int(self.num_timesteps),
            "evaluation": {"mean_reward": float(self.parent.best_mean_reward), "episodes": self.parent.n_eval_episodes,
                           "seeds": f"{self.parent.eval_seed} + robot index"},
        }
        return True


class HeldOutEvaluation(EvalCallback):
    """SB3's EvalCallback on the same episodes every time: the eval env is reseeded with
    ``eval_seed`` (robot i: eval_seed + i) before each evaluation, so the best-model choice compares
    policies, not episode draws. Deterministic actions; ``best_model.zip`` and
    ``best_model_vecnormalize.pkl`` in ``directory``; ``best_mean_reward`` may carry over a resumed
    run's best."""

    def __init__(self, eval_env: VecEnv, eval_seed: int, directory: Path, eval_freq: int, n_eval_episodes: int, **kwargs: Any) -> None:
        directory = Path(directory)
        super().__init__(
            eval_env,
            callback_on_new_best=SaveBest(directory / f"{BEST_MODEL}.zip"),
            n_eval_episodes=n_eval_episodes,
            eval_freq=eval_freq,
            log_path=str(directory / "evaluations"),
            deterministic=True,
            **kwargs,
        )
        self.eval_seed = eval_seed
        self.saved_best: dict[str, Any] | None = None

    def _on_step(self) -> bool:
        if self.eval_freq > 0 and self.n_calls % self.eval_freq == 0:
            self.eval_env.seed(self.eval_seed)
        return super()._on_step()
