"""During training: periodic evaluation on held-out episodes keeping the best model, and checkpoints,
each stored as a model directory (:mod:`wmr_train.model_store`) with its card."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback, EvalCallback
from stable_baselines3.common.vec_env import VecEnv

from wmr_train.model_store import save_model

BEST_MODEL = "best_model"


class SaveBest(BaseCallback):
    """On a new best evaluation: store the model as ``directory`` with ``card`` and the evaluation."""

    def __init__(self, directory: Path, card: dict[str, Any]) -> None:
        super().__init__()
        self.directory, self.card = Path(directory), card

    def _on_step(self) -> bool:
        self.parent.saved_best = {
            "model_steps": int(self.num_timesteps),
            "evaluation": {"mean_reward": float(self.parent.best_mean_reward), "episodes": self.parent.n_eval_episodes,
                           "seeds": f"{self.parent.eval_seed} + robot index"},
        }  # fmt: skip
        save_model(self.model, self.directory, {**self.card, **self.parent.saved_best})
        return True


class HeldOutEvaluation(EvalCallback):
    """SB3's EvalCallback on the same episodes every time: the eval env is reseeded with
    ``eval_seed`` (robot i: eval_seed + i) before each evaluation, so the best-model choice compares
    policies, not episode draws. Deterministic actions; the best model goes to
    ``directory/best_model/``; ``best_mean_reward`` may carry over a resumed run's best, and
    :meth:`continue_record` its record of evaluations."""

    def __init__(self, eval_env: VecEnv, eval_seed: int, directory: Path, card: dict[str, Any], eval_freq: int, n_eval_episodes: int,
                 **kwargs: Any) -> None:  # fmt: skip
        directory = Path(directory)
        super().__init__(
            eval_env,
            callback_on_new_best=SaveBest(directory / BEST_MODEL, card),
            n_eval_episodes=n_eval_episodes,
            eval_freq=eval_freq,
            log_path=str(directory / "evaluations"),
            deterministic=True,
            **kwargs,
        )
        self.eval_seed = eval_seed
        self.saved_best: dict[str, Any] | None = None

    def continue_record(self, resumed_at: int) -> None:
        """Keep the evaluations a resumed run's folder records (``evaluations/evaluations.npz``, plain arrays) up to
        ``resumed_at``, the step it resumes at, so that its record goes on instead of starting again; those after it
        (a killed segment's, past the checkpoint it resumes from) are dropped: the resumed run evaluates those steps again."""
        if self.log_path is None or not Path(self.log_path + ".npz").is_file():
            return
        with np.load(self.log_path + ".npz", allow_pickle=False) as record:
            kept = np.asarray(record["timesteps"]) <= resumed_at
            self.evaluations_timesteps = [int(steps) for steps in record["timesteps"][kept]]
            self.evaluations_results = [list(results) for results in record["results"][kept]]
            self.evaluations_length = [list(lengths) for lengths in record["ep_lengths"][kept]]

    def _on_step(self) -> bool:
        if self.eval_freq > 0 and self.n_calls % self.eval_freq == 0:
            self.eval_env.seed(self.eval_seed)
        return super()._on_step()


class Checkpoints(BaseCallback):
    """Every ``every`` calls (one call steps every robot), store ``directory/<prefix>_<steps>_steps/`` (an off-policy
    run's with its replay buffer, which a resumed run continues with). Its card's ``wall_time_s`` is the training's
    so far (``wall_time_before``, the resumed model's, plus this segment's), and so is its segment in progress (this
    segment's), so that a run resumed from a checkpoint of a killed segment counts that segment's time up to it."""

    def __init__(self, every: int, directory: Path, card: dict[str, Any], prefix: str = "ppo", wall_time_before: float = 0.0) -> None:
        super().__init__()
        self.every, self.directory, self.card, self.prefix = every, Path(directory), card, prefix
        self.wall_time_before, self.began = wall_time_before, 0.0

    def _on_training_start(self) -> None:
        self.began = time.perf_counter()

    def _on_step(self) -> bool:
        if self.n_calls % self.every == 0:
            steps, elapsed = int(self.num_timesteps), time.perf_counter() - self.began
            segments = [*self.card["segments"][:-1], {**self.card["segments"][-1], "wall_time_s": round(elapsed, 1)}]
            card = {**self.card, "model_steps": steps, "wall_time_s": round(self.wall_time_before + elapsed, 1), "segments": segments}
            save_model(self.model, self.directory / f"{self.prefix}_{steps}_steps", card, with_buffer=True)
        return True
