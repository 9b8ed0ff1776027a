# PPO hyperparameters for WMRSlip-v0, rl-baselines3-zoo format. Both commands read this entry:
#   wmr train                      (wmr_train.cli; see `wmr train --help`)
#   python -m rl_zoo3.train --algo ppo --env WMRSlip-v0 --gym-packages wmr_gym --conf-file train/ppo.yml
#
# Search (2026-12-14, seed 0, IAE = mean over 20 held-out random-scenario episodes, seeds 10000+, deterministic
# policy; FSMC scores 0.14 and FBTC 4.3 on the same episodes):
#   plain env reward, 8 envs x 256 steps, gamma 0.99, 200k steps: every episode diverged (IAE 2.8):
#     the reward is <= 0 and divergence ends the episode without penalty, so PPO learned to diverge.
#   + no termination (max_position_error 1000): IAE 13 at 300k (reward saturates far away).
#   + survival bonus 1 (wmr_train.shaping): no divergence, IAE 1.1 at 300k. (The env's reward was then
#     made non-negative, r_new = r_old + 1 + effort_weight, a constant shift; the runs from here on
#     marked * used it, with the bonus on top.)
#   + actions scaled to 3 m/s, 10 rad/s and log_std_init -1: slower, IAE 12.9 at 300k.
#   + error_scale 0.2: IAE 9.5 at 400k (3 of 20 diverged).
#   32 envs x 128 steps, batch 1024 (one update per 4096 steps, ~12-15k steps/s here):
#     gamma 0.99: IAE 2.3 at 800k; gamma 0.98: IAE 0.26 at 800k, 0.064 at 3M (paper 0.090).
#     effort_weight 0.1, effort_scale 1000 (bonus 1.1): IAE 0.18 at 3M, P_avg no lower.
#     * effort_weight 0.3, effort_scale 300 (bonus 1.3): IAE 0.20 at 3M, P_avg 287 (vs 753): effort
#       down 2.6x, tracking 3x worse; the issue's bar is IAE, so the default weights stay.
#     * learning_rate lin_3e-4: IAE 0.145 at 3M (constant: 0.064). Seed 1 (constant): IAE 0.30 at 3M,
#       so seeds matter as much as these settings at 3M steps.
#     * net 128x128 (constant lr): IAE 0.22, 0.12, 0.105, 0.085 at 0.75/1.5/2.25/3M, steadily down.
# Winner: below: 32 envs x 128 steps, gamma 0.98, 128x128, constant lr 3e-4, the default reward
# weights, survival bonus 1, 12M steps (21 min here). The bonus must be at least 1 + effort_weight
# when the env reward is <= 0; with today's non-negative env reward it is a constant shift.
# Shipped model (train/models/ppo/card.json: best held-out evaluation, at 11.3M steps), wmr bench on 100
# held-out random episodes: IAE 0.041 [0.038, 0.044] vs FSMC 0.170, FBTC 5.08; P_avg 319 vs 16;
# chattering 73 vs 16 1/s. Learning curve (IAE, 20 episodes): 0.14 at 1M, 0.084 at 2M, 0.063 at
# 5M, 0.049 at 9M, 0.045 at 12M.
# * The same at 12M with effort_weight 0.3, effort_scale 300: IAE 0.099 at its best evaluation
#   (2.7M), then effort falls and error rises: at 12M IAE 0.20 (above FSMC's 0.17), P_avg 56,
#   chattering 24 1/s. Not shipped: IAE is the quality bar.
WMRSlip-v0:
  n_envs: 32
  n_timesteps: !!float 12e6
  policy: 'MlpPolicy'
  normalize: "dict(norm_obs=True, norm_reward=True)"
  env_wrapper:
    - wmr_train.action_scaling.RescaledAction:
        max_speed: 6.0
        max_turn_rate: 40.0
    - wmr_train.shaping.SurvivalBonus:
        bonus: 1.0
  env_kwargs:
    max_position_error: 5.0  # the env's default when the shipped model was trained (now 10 m)
    reward:
      error_scale: 0.5
      effort_weight: 0.05
      effort_scale: 10.0
  n_steps: 128
  batch_size: 1024
  gamma: 0.98
  gae_lambda: 0.95
  n_epochs: 10
  ent_coef: 0.0
  learning_rate: !!float 3e-4
  clip_range: 0.2
  policy_kwargs: "dict(net_arch=dict(pi=[128, 128], vf=[128, 128]), log_std_init=0.0)"
