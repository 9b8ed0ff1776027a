# A learned agent that starts from an expert: `wmr distill --expert NAME --seed S --out DIR` reads this entry
# (wmr_cli.distill): the env, reward and network of the distillation (wmr_train.cloning), and the PPO that
# fine-tunes the distilled policy (wmr train --algo bc-ppo --init-from DIR/distilled, wmr_train.bc_ppo).
# Differences from train/ppo.yml, and why:
# - reward: effort-aware and sharp. The expert tracks to millimetres, where error_scale 0.5 m leaves no
#   gradient (1 - tanh(e / 0.5) is flat near 0): error_scale 0.02 m. Effort by the log shape, which prices
#   each doubling of P = v'^2 + omega^2 the same, so chattering costs and a rare transient spike does not
#   dominate; weight 0.3 (a halving of P_avg near 140 is worth less than a doubling of a 2 mm error).
# - log_std_init -4.5 (std 0.011 of the [-1, 1] box, 0.07 m/s and 0.44 rad/s): exploration starts near the
#   expert. The policy commands v itself, so a speed noise of sigma reads as an acceleration sigma / dt:
#   at -2.5 (0.5 m/s) every exploring step would cost P = 2500, far above the expert's P_avg.
# - learning_rate 1e-4, clip_range 0.1, n_epochs 5: small steps from a good policy.
# - bc_coef 1, bc_anneal_steps 1.5e5: the anchor to the distilled policy fades over the first half of the
#   0.3 M steps (what 30 minutes of a 2-core machine shared by five jobs holds).
WMRSlip-v0:
  n_envs: 32
  n_timesteps: !!float 3e5
  policy: 'MlpPolicy'
  normalize: "dict(norm_obs=True, norm_reward=True)"
  env_wrapper:
    - wmr_train.action_scaling.RescaledAction:
        max_speed: 6.0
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
