# The real loop's learned agent (docs/distillation.md, "On the real loop"): the delay-compensated realistic MPC
# (mpc-predicted) distilled into a residual over the delay-compensated STSMC (stsmc-predicted), on a domain-randomized
# WMRSlipRealistic-v0, one command per training seed S:
#   wmr distill --expert mpc-predicted --conf-file train/distill_realistic.yml --n-envs 24 --bc-steps 800
#       --dagger-rounds 2 --dagger-steps 400 --epochs 30 --total-steps 0 --seed S --out DIR
# Domain randomization (assumption 35): the random scenario draws each stressor's level per episode in [0, its
# argument]; here the arguments are 1.5 times WMRSlipRealistic-v0's (wmr_gym.REALISTIC_STRESSORS), the latency's
# rounded up to 2 periods, so the training episodes hold the evaluation's levels and beyond.
# The base predicts over that loop (latency 2, lag 0.03 s: it identifies each episode's latency in {0, 1, 2} and lag in
# 0.03 s x LAG_SHARES online, wmr_baselines.prediction); the expert, built for this env (make_agent(name, env=env)),
# over the same loop. The policy sees the observation, the last 2 commands sent (the commands in flight under a
# latency of up to 2, assumption 36), and the base's command (observe_base), and adds (0.5 m/s, 10 rad/s) * a to it.
# train/distill_residual.yml's reward, network and fine-tuning PPO.
WMRSlip-v0:
  n_envs: 32
  n_timesteps: !!float 3e5
  policy: 'MlpPolicy'
  normalize: "dict(norm_obs=True, norm_reward=True)"
  env_wrapper:
    - wmr_train.action_map.ResidualAction:
        base: stsmc-predicted
        base_gains:
          latency: 2
          actuator_lag: 0.03
        bound: [0.5, 20.0]
        observe_base: true
        history: 0
        observation_history: 6
    - wmr_train.shaping.SurvivalBonus:
        bonus: 1.0
  env_kwargs:
    position_noise: 0.015
    heading_noise: 0.015
    velocity_noise: 0.075
    latency: 2
    actuator_lag: 0.03
    model_mismatch: 0.075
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
