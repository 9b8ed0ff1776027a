# The shipped distilled agent's recipe (docs/distillation.md): the realistic MPC, at lambda 3e-6 with the other gains
# of mpc-tuned, distilled into a residual over tuned STSMC, one command per training seed S:
#   wmr distill --expert mpc --expert-gains '{"lam": 3e-6, "horizon": 0.12309120323867116,
#       "terminal_weight": 4.038638090420333, "smoothing": 0.002843273254116258}'
#       --conf-file train/distill_residual.yml --epochs 30 --checkpoint-freq 100000 --seed S --out DIR
# The policy adds a bounded residual (0.5 m/s, 10 rad/s) to tuned STSMC's command, which it observes (observe_base);
# the distillation's targets are the expert's command less STSMC's over the bound (ResidualMap.action_of). A zero
# residual is tuned STSMC, whose feedback stays in the loop: the clone's errors are corrected, not integrated.
# train/distill.yml's reward, network and fine-tuning PPO.
#
# The expert's lambda, on the same range: 3e-6 0.0144 / 60.9, 2e-6 0.0134 / 72.6, 5e-6 0.0159 / 51.3.
# Search (seed 0, 64 robots, 3 DAgger rounds, 30 epochs, distilled model only; IAE / P_avg = means over the
# training-time evaluation range, random seeds 1,000,500..1,000,519; there the expert scores 0.0144 / 60.9,
# tuned STSMC 0.0187 / 63.9, BSMC 0.0212 / 73.8, tuned BSMC 0.0185 / 126.6, tuned FSMC 0.0253 / 37.2):
#   residual over BSMC, bound (0.5, 5): 0.0205 / 78.8; (1.5, 15): 0.0197 / 74.2, with 80 epochs 0.0214 / 82.7,
#     with 256 robots of shorter rollouts (300 + 3 x 200 steps, 4 times the episode starts) 0.0249 / 82.3;
#     BSMC's command clipped to the action box first (base_limit), bound (1.5, 40): 0.0289 / 78.0; (1.5, 80):
#     0.128 / 210. The clone keeps BSMC's start, where the MPC's error falls 5 times faster (4 mm against 22
#     mm after 0.1 s): the start's commands of a standing robot are too few in the data to be learned.
#   residual over tuned STSMC, bound (1.5, 15): 0.0184 / 81.8; (0.5, 10): 0.0167 / 63.2, this file. Tuned
#     STSMC's start is cheap (a quarter of its effort is spent in the first second, against four fifths of
#     BSMC's); its steady state chatters, and there the residual learns the MPC's smoother command.
WMRSlip-v0:
  n_envs: 32
  n_timesteps: !!float 3e5
  policy: 'MlpPolicy'
  normalize: "dict(norm_obs=True, norm_reward=True)"
  env_wrapper:
    - wmr_train.action_map.ResidualAction:
        base: stsmc-tuned
        bound: [0.5, 10.0]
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
