# PPO hyperparameters for WMRSlip-v0 in rl-baselines3-zoo's format (provisional, search below).
WMRSlip-v0:
  n_envs: 8
  n_timesteps: !!float 2e6
  policy: 'MlpPolicy'
  normalize: "dict(norm_obs=True, norm_reward=True)"
  env_wrapper:
    - train.action_scaling.RescaledAction:
        max_speed: 6.0
        max_turn_rate: 40.0
    - train.shaping.SurvivalBonus:
        bonus: 1.0
  env_kwargs:
    reward:
      error_scale: 0.5
      effort_weight: 0.05
      effort_scale: 10.0
  n_steps: 256
  batch_size: 256
  gamma: 0.99
  gae_lambda: 0.95
  n_epochs: 10
  ent_coef: 0.0
  learning_rate: !!float 3e-4
  clip_range: 0.2
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), log_std_init=0.0)"
