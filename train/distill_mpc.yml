# The distillation through the paper's input (eq. 12), the acceleration action map:
#   wmr distill --expert mpc-tuned --conf-file train/distill_mpc.yml --epochs 100 --seed S --out DIR
# (wmr_cli.distill). The same reward, network and fine-tuning PPO as train/distill.yml, but the policy commands
# u = (v', omega) through wmr_train.action_map.AccelerationAction and the map integrates v, so an error of the
# student is an error of u, not of v (through RescaledAction a step-to-step error of v of 0.06 m/s, 0.01 of the
# box, reads as v' = 6 m/s^2). The MPC's applied v' (lambda 1e-6, tuning robots 1000-1003, 600 steps) is below
# 2.7 m/s^2 on 90 % of the steps and 23 m/s^2 on 99 %, and changes sign on 1.5 % of them: smooth, but its start
# from rest reaches v' of 100 m/s^2 and more. Measured with mpc-tuned as the expert (seed 0, 64 robots, 100
# epochs per round, evaluation seeds 1,000,500-1,000,519): max_acceleration 30 m/s^2 without error features,
# round-0 actor MSE 1.7e-3; with error_scale 2 mm (the errors in log scale, AccelerationMap.features) 1.05e-3 at
# 30 m/s^2 and 3.7e-4 at 100 m/s^2, whose clone is the best of the three (median episode IAE about 4 times
# the expert's, one episode in 20 diverging; fine-tuned, none). max_turn_rate 40 rad/s, the env's bound.
# The shipped distilled agent uses train/distill.yml; this file is the documented alternative.
WMRSlip-v0:
  n_envs: 32
  n_timesteps: !!float 3e5
  policy: 'MlpPolicy'
  normalize: "dict(norm_obs=True, norm_reward=True)"
  env_wrapper:
    - wmr_train.action_map.AccelerationAction:
        max_acceleration: 100.0
        max_turn_rate: 40.0
        error_scale: 0.002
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
