# TQC hyperparameters for WMRSlip-v0, rl-baselines3-zoo format (`wmr train --algo tqc`; sb3-contrib).
# Start: rl-zoo3's TQC entries (SAC's settings with 2 critics of 25 quantiles, 2 dropped per critic), on the
# objective reward (lambda 1e-5), with sac.yml's networks and update-to-data ratio.
# The representation of train/sac.yml (its search in its comments, run with SAC; carried over, not searched here): a
# control period of 0.02 s, the agent then running at the benchmark's 0.01 s (`wmr train --eval-dt 0.01`), and the
# velocity map with the errors in log scale (error_scale 5 mm).
WMRSlip-v0:
  n_envs: 8
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  normalize: "dict(norm_obs=True, norm_reward=False)"
  env_wrapper:
    - wmr_train.action_map.VelocityAction:
        error_scale: 0.005
  env_kwargs:
    dt: 0.02
    max_episode_steps: 500
    reward:
      objective_lambda: !!float 1e-5
      objective_horizon: 500
  learning_rate: !!float 7.3e-4
  buffer_size: 300000
  batch_size: 256
  learning_starts: 10000
  gamma: 0.98
  tau: 0.02
  train_freq: 1
  gradient_steps: 2
  ent_coef: 'auto'
  top_quantiles_to_drop_per_net: 2
  policy_kwargs: "dict(net_arch=[128, 128], n_critics=2)"
