# The MPC expert distilled through the paper's input (eq. 12), the acceleration action map:
#   wmr distill --expert mpc --expert-gains '{"lam": 1e-7}' --conf-file train/distill_mpc.yml --seed S --out DIR
# (wmr_bench.distill). The same reward, network and fine-tuning PPO as train/distill.yml, but for the map:
# - wmr_train.action_map.AccelerationAction instead of RescaledAction: the policy commands u = (v', omega) and
#   the map integrates v (eq. 12), so an error of the student is an error of u, not of v. Through RescaledAction
#   a step-to-step error of v of 0.06 m/s (0.01 of the box) reads as v' = 6 m/s^2, and the clone of a classical
#   expert paid 1.6 x its expert's P_avg for it.
# - max_acceleration 30 m/s^2: the MPC's |v'| is below 2.8 m/s^2 on 90 % of the steps and 27 m/s^2 on 99 %
#   (tuning robots 1000-1003, 600 steps); its start transients (up to 400 m/s^2) are cut, which costs a slower
#   first tenth of a second and saves effort. max_turn_rate 40 rad/s, the env's bound (the MPC reaches 37).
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
