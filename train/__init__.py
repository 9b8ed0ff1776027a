"""PPO on WMRSlip-v0: the training command (``wmr_train.cli``), its hyperparameters (``train/ppo.yml``,
rl-zoo3 format), the action rescaling wrapper, models stored as data (``wmr_train.model_store``), their
import from SB3 and rl-zoo3 (``wmr_train.importing``) and use from plain SB3 (``wmr_train.sb3_export``),
trained policies as agents (``wmr_train.agent.LearnedAgent``), the residual and acceleration action
maps (``wmr_train.action_map``) and PPO with the CAPS smoothness terms (``wmr_train.caps``).

Importing this package imports nothing heavy: torch and stable-baselines3 load with the modules
that need them.
"""

if __name__ != "wmr_train":  # this folder found under its own name, e.g. from a checkout's root (README, "Import names")
    raise ImportError(f"wmr-gym's training code is imported as wmr_train since 0.2 (the folder keeps its name): "
                      f"replace 'import {__name__}' by 'import wmr_train'")

