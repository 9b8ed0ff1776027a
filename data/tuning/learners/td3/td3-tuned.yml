# td3 tuned by `wmr tune-learner td3 --backend sbx --trials 16 --steps 200000 --num-cpus 2 --out runs/tune-learner --verbose`: the best of 16 trials of 200000 env steps, value 0.89688 (card: td3-tuned.json)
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
  learning_rate: 0.001053107716012787
  buffer_size: 300000
  batch_size: 256
  learning_starts: 10000
  gamma: 0.9868901777606395
  tau: 0.001365557672599528
  train_freq: 1
  gradient_steps: 5
  noise_type: normal
  noise_std: 0.11679697872659338
  policy_kwargs:
    net_arch:
    - 128
    - 128
