# The real loop's learned agent, distilled-realistic (docs/distillation.md, "On the real loop"): the delay-compensated
# STSMC with its realistic tuned gains (stsmc-predicted-realistic-tuned) distilled into a residual over the
# delay-compensated STSMC with its paper gains (stsmc-predicted) that sees the observation and the 6 before it
# (assumption 36), on a domain-randomized WMRSlipRealistic-v0 (assumption 35). One command per training seed S:
#   wmr distill --expert stsmc-predicted-realistic-tuned --conf-file train/distill_realistic.yml --epochs 25
#       --total-steps 0 --seed S --out DIR
# Domain randomization: the random scenario draws each stressor's level per episode in [0, its argument]; here the
# arguments are 1.5 times WMRSlipRealistic-v0's (wmr_gym.REALISTIC_STRESSORS), the latency's rounded up to 2 periods, so
# the training episodes hold the evaluation's levels and beyond.
# The base predicts over that loop (latency 2, lag 0.03 s: it identifies each episode's latency in {0, 1, 2} and lag in
# 0.03 s x LAG_SHARES online, wmr_baselines.prediction), and is told each period what was sent (base plus residual); the
# expert, built for this env (make_agent(name, env=env)), predicts over the same loop, told the same. The policy adds
# (0.5 m/s, 20 rad/s) * a to the base's command, which it observes (observe_base).
# Measured on the training-time evaluation range (20 random episodes of WMRSlipRealistic-v0, seeds 1,000,500..; mean IAE /
# P_avg; there stsmc-predicted scores 0.0699 / 41.4, stsmc-predicted-realistic-tuned 0.0626 / 222, mpc-predicted
# 0.0689 / 401), seed 0 of each, the distilled model:
#   this file: 0.0722 / 282.
#   the MPC (mpc-predicted) as the expert (24 robots, 800 + 2 x 400 steps, bound (0.5, 10), the last 2 commands sent
#     observed): 0.0710 / 591; under the noise the MPC is a poor teacher (its labels' MSE 0.8, its effort 10 times the base's).
#   a teacher seeing the noise-free observation (--teacher-view noise-free, assumption 37): stsmc-predicted (64 robots,
#     1000 + 3 x 500 steps): bound (0.5, 10) with the last 2 commands sent 0.104 / 38.6; bound (0.5, 40) 0.107 / 39.8;
#     bound (0.5, 20) without them 0.106 / 42.0; mpc-predicted (32 robots, 1000 + 2 x 500 steps, bound (0.5, 20)) 0.1225 / 203.
#     Without noise these teachers score 0.035 / 22 and 0.024 / 61 (8 episodes); their students, who see the noise, do
#     not: regressed on noisy inputs, the teacher's response to errors below the noise is attenuated.
# train/distill_residual.yml's reward, network and fine-tuning PPO (not run: --total-steps 0).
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
