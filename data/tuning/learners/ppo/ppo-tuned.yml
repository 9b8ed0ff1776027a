# ppo tuned by `wmr tune-learner ppo --trials 16 --steps 200000 --num-cpus 2 --out runs/tune-learner --verbose`: the best of 16 trials of 200000 env steps, value 5.318 (card: ppo-tuned.json)
WMRSlip-v0:
  n_envs: 32
  n_timesteps: 10000000.0
  policy: MlpPolicy
  normalize: dict(norm_obs=True, norm_reward=True)
  env_wrapper:
  - wmr_train.action_map.VelocityAction:
      error_scale: 0.005
  env_kwargs:
    dt: 0.02
    max_episode_steps: 500
    reward:
      objective_lambda: 1.0e-05
      objective_horizon: 500
  n_steps: 128
  batch_size: 2048
  gamma: 0.9955696247547817
  gae_lambda: 0.9291788226133313
  n_epochs: 9
  ent_coef: 0.0
  learning_rate: 0.0005910317077425306
  clip_range: 0.20315552394194242
  policy_kwargs:
    net_arch:
      pi:
      - 64
      - 64
      vf:
      - 64
      - 64
    log_std_init: -0.4329079968716809
