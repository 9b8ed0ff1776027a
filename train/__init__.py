"""PPO on WMRSlip-v0: the training command (``train.cli``), its hyperparameters (``train/ppo.yml``,
rl-zoo3 format), the action rescaling wrapper and the trained agent (``train.agent.PPOAgent``).

Importing this package imports nothing heavy: torch and stable-baselines3 load with the modules
that need them.
"""
