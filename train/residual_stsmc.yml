# Residual PPO over the super-twisting FSMC, effort-aware (issue 11), rl-baselines3-zoo format:
#   wmr train --conf-file train/residual_stsmc.yml --seed 0 --out runs/residual-stsmc
# The policy adds a bounded residual (0.1 m/s, 2 rad/s) to the command of STSMC at effort-aware gains
# (beta 5, L 20: the lowest-IAE STSMC whose P_avg is at most FSMC's on the classical tuning seeds
# 1000..1099: IAE 0.078 at P_avg 13.9 against FSMC's 0.162 at 14.5), sees that command
# (observe_base), and is rewarded with the linear effort term, whose slope 20/2000 per unit of
# v'^2 + omega^2 is felt over the whole range agents occupy.
#
# Search (2026-12-14/15, seed 0, 1M steps or less; IAE / P_avg = means over 20 random episodes,
# seeds 1,000,500..1,000,519, deterministic policy; FSMC 0.186 / 19.0, STSMC 0.031 / 24.6 there):
#   residual on default STSMC, bound (0.1, 1.0), linear effort w 1 s 500, log_std_init -1:
#     0.032 / 24.0 at 250k, 0.036 / 23.9 at 500k; held-out reward flat to 1M: it only shrank its noise.
#   + bound (0.2, 2.0), w 2, gSDE, log_std_init -2: 0.20 / 36.6 at 250k, worse on both axes.
#   + observe_base, bound (0.1, 2.0), w 8 s 2000: 0.032 / 24.5 at 250k, the base's own figures.
#   Where STSMC spends its effort: the first second (initial offsets, standing starts) costs 10.3
#   of its 24.6, and low-pass filtering its command does not lower P_avg (the loop compensates).
#   STSMC gain grid on the classical tuning seeds 1000..1099 (FSMC 0.162 / 14.5 there): beta 5,
#   L 20 gives 0.078 / 13.9, beta 8, L 20 0.058 / 14.6, beta 10, L 10 0.098 / 14.1, the default
#   (30, 40) 0.031 / 20.4: the base below is the lowest IAE with P_avg at most FSMC's.
#   This file (base beta 5, L 20): 100 episodes from 1,000,500: base alone 0.079 / 15.3, the
#   selected model (200k steps) 0.083 / 15.3, FSMC 0.171 / 16.1. gamma 0.9, lr 1e-3,
#   log_std_init -1 instead: held-out reward flat to 400k, stopped. This file to 3M steps (100
#   episodes from 1,000,500): IAE 0.084, 0.092, 0.098, 0.117, 0.115, 0.130 at 0.5..3M, P_avg 15.2
#   to 16.6: longer training drifts away from the base and worsens.
# Shipped: train/models/residual-stsmc/ (seed 0, best held-out reward, 200k steps). On the
# benchmark's 100 held-out episodes: IAE 0.088 [0.078, 0.099], P_avg 15.7 [13.6, 18.1] against
# FSMC's 0.170 [0.157, 0.182], 16.1 [14.1, 18.5]; seeds 1 and 2 0.085 / 15.5 and 0.083 / 15.7.
# The learned residual itself changes little: most of the gain over FSMC is the base's.
WMRSlip-v0:
  n_envs: 32
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  normalize: "dict(norm_obs=True, norm_reward=True)"
  env_wrapper:
    - wmr_train.action_map.ResidualAction:
        base: stsmc
        base_gains: {beta: 5.0, disturbance_rate_bound: 20.0}
        bound: [0.1, 2.0]
        observe_base: true
  env_kwargs:
    reward:
      error_scale: 0.5
      effort_weight: 20.0
      effort_scale: 2000.0
      effort_shape: linear
  n_steps: 128
  batch_size: 1024
  gamma: 0.98
  gae_lambda: 0.95
  n_epochs: 10
  ent_coef: 0.0
  learning_rate: !!float 3e-4
  clip_range: 0.2
  policy_kwargs: "dict(net_arch=dict(pi=[128, 128], vf=[128, 128]), log_std_init=-2.0)"
