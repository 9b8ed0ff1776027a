# The distillation through the paper's input (eq. 12), the acceleration action map:
#   wmr distill --expert mpc --expert-gains '{"lam": 1e-6}' --conf-file train/distill_mpc.yml --seed S --out DIR
# (wmr_bench.distill). The same reward, network and fine-tuning PPO as train/distill.yml, but the policy commands
# u = (v', omega) through wmr_train.action_map.AccelerationAction and the map integrates v, so an error of the
# student is an error of u, not of v (through RescaledAction a step-to-step error of v of 0.06 m/s, 0.01 of the
# box, reads as v' = 6 m/s^2). max_acceleration 30 m/s^2: the MPC's |v'| is below 2.8 m/s^2 on 90 % of the steps
# and 27 m/s^2 on 99 % (tuning robots 1000-1003, 600 steps); max_turn_rate 40 rad/s, the env's bound.
# Measured with the MPC expert (seed 0, 64 robots, recipe seeds): the MPC's v' is nearly bang-bang at small
# lambda, switching sign from step to step, so the student cannot fit it (actor MSE 0.31 and 0.37 after DAgger
# rounds 1 and 2, against 0.018 through RescaledAction) and drives badly (mean reward per step 1.17 and 1.27,
# the expert 2.18). The shipped distilled agent uses train/distill.yml; this file is the documented alternative.
WMRSlip-v0:
  n_envs: 32
  n_timesteps: !!float 3e5
  policy: 'MlpPolicy'
  normalize: "dict(norm_obs=True, norm_reward=True)"
  env_wrapper:
    - wmr_train.action_map.AccelerationAction:
        max_acceleration: 30.0
        max_turn_rate: 40.0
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
