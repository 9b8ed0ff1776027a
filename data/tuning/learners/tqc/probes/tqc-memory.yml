# tqc-tuned.yml (data/tuning/learners/tqc) with the velocity map's error_memory of 1 s: the probe of the errors' memory on TQC
WMRSlip-v0:
  n_envs: 8
  n_timesteps: 1000000.0
  policy: MlpPolicy
  normalize: dict(norm_obs=True, norm_reward=False)
  env_wrapper:
  - wmr_train.action_map.VelocityAction:
      error_scale: 0.005
      error_memory: 1.0
  env_kwargs:
    dt: 0.02
    max_episode_steps: 500
    reward:
      objective_lambda: 1.0e-05
      objective_horizon: 500
  learning_rate: 0.0006900615471690868
  buffer_size: 300000
  batch_size: 128
  learning_starts: 10000
  gamma: 0.9734443891500106
  tau: 0.001679139877041852
  train_freq: 1
  gradient_steps: 7
  ent_coef: auto
  top_quantiles_to_drop_per_net: 0
  policy_kwargs:
    net_arch:
    - 64
    - 64
    n_critics: 2
    n_quantiles: 34
