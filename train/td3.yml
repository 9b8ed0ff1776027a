# TD3 hyperparameters for WMRSlip-v0, rl-baselines3-zoo format (`wmr train --algo td3`).
# Start: rl-zoo3's TD3 entries for small continuous-control tasks (gamma 0.98, buffer 3e5, batch 256, learning_starts
# 1e4, Gaussian exploration noise 0.1, learning rate 1e-3), on the objective reward (lambda 1e-5),
# with sac.yml's networks (128 x 128) and update-to-data ratio (8 robots, 2 gradient steps).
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
  learning_rate: !!float 1e-3
  buffer_size: 300000
  batch_size: 256
  learning_starts: 10000
  gamma: 0.98
  tau: 0.005
  train_freq: 1
  gradient_steps: 2
  noise_type: 'normal'
  noise_std: 0.1
  policy_kwargs: "dict(net_arch=[128, 128])"
