# The distillation of an MPC into a residual over BSMC (train/distill.yml's reward, network and fine-tuning PPO):
#   wmr distill --expert mpc --expert-gains '{"lam": 3e-6, ...}' --conf-file train/distill_residual.yml --seed S --out DIR
# The policy adds a bounded residual to BSMC's command, which it observes (observe_base), and the distillation's
# targets are the expert's command less BSMC's over the bound (ResidualMap.action_of). A zero residual is BSMC.
WMRSlip-v0:
  n_envs: 32
  n_timesteps: !!float 3e5
  policy: 'MlpPolicy'
  normalize: "dict(norm_obs=True, norm_reward=True)"
  env_wrapper:
    - wmr_train.action_map.ResidualAction:
        base: bsmc
        bound: [0.5, 5.0]
        observe_base: true
    - wmr_train.shaping.SurvivalBonus:
        bonus: 1.0
  env_kwargs:
    reward:
      error_scale: 0.02
      effort_weight: 0.3
      effort_scale: 10000.0
      effort_shape: log
  n_steps: 128
  batch_size: 1024
  gamma: 0.98
  gae_lambda: 0.95
  n_epochs: 5
  ent_coef: 0.0
  learning_rate: !!float 1e-4
  clip_range: 0.1
  bc_coef: 1.0
  bc_anneal_steps: !!float 1.5e5
  policy_kwargs: "dict(net_arch=dict(pi=[128, 128], vf=[128, 128]), log_std_init=-4.5)"
