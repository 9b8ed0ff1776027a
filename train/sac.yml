# SAC hyperparameters for WMRSlip-v0, rl-baselines3-zoo format (`wmr train --algo sac`; or
#   python -m rl_zoo3.train --algo sac --env WMRSlip-v0 --gym-packages wmr_gym --conf-file train/sac.yml).
# Start: rl-zoo3's SAC entries for small continuous-control tasks (gamma 0.98, tau 0.02, buffer 3e5, batch 256,
# learning_starts 1e4, automatic entropy), on the objective reward (its return is minus the ranked J_lambda,
# lambda 1e-5) and the normalized action box; networks narrowed to 128 x 128 and 8 robots with 2 gradient steps
# per vector step (an update-to-data ratio of 1/4), which is what 2 CPU cores train in 30 minutes.
WMRSlip-v0:
  n_envs: 8
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  normalize: "dict(norm_obs=True, norm_reward=False)"
  env_kwargs:
    action_scale: normalized
    reward:
      objective_lambda: !!float 1e-5
  learning_rate: !!float 7.3e-4
  buffer_size: 300000
  batch_size: 256
  learning_starts: 10000
  gamma: 0.98
  tau: 0.02
  train_freq: 1
  gradient_steps: 2
  ent_coef: 'auto'
  policy_kwargs: "dict(net_arch=[128, 128])"
