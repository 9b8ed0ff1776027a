# sac tuned by `wmr tune-learner sac --backend sbx --trials 16 --steps 200000 --num-cpus 2 --out runs/tune-learner --verbose`: the best of 16 trials of 200000 env steps, value 0.62409 (card: sac-tuned.json)
WMRSlip-v0:
  n_envs: 8
  n_timesteps: 1000000.0
  policy: MlpPolicy
  normalize: dict(norm_obs=True, norm_reward=False)
  env_wrapper:
  - wmr_train.action_map.VelocityAction:
      error_scale: 0.005
  env_kwargs:
    dt: 0.02
    max_episode_steps: 500
    reward:
      objective_lambda: 1.0e-05
      objective_horizon: 500
  learning_rate: 0.00073
  buffer_size: 300000
  batch_size: 256
  learning_starts: 10000
  gamma: 0.98
  tau: 0.02
  train_freq: 1
  gradient_steps: 2
  ent_coef: auto
  policy_kwargs:
    net_arch:
    - 128
    - 128
