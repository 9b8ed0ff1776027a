# PPO on the objective reward (its return is minus the ranked J_lambda, lambda 1e-5; wmr_gym.reward), from scratch:
#   wmr train --conf-file train/ppo_objective.yml --eval-dt 0.01 --out runs/ppo-objective
# train/ppo.yml's PPO (32 envs x 128 steps, gamma 0.98, 128 x 128, lr 3e-4) without its survival bonus and termination
# bound (the objective charges a diverged episode the rest of its horizon), with a smaller initial exploration noise,
# and on the off-policy learners' representation (train/sac.yml): a control period of 0.02 s (10 s episodes of 500
# periods; the agent then runs at the benchmark's 0.01 s, evaluated every period) and the velocity map with the
# errors in log scale (error_scale 5 mm). Search (2026-12-24, seed 0, J_lambda = mean over the 20 evaluation
# episodes of the training-time range, seeds 1,000,000+, at dt 0.01, deterministic policy):
#   0.01 s, actions rescaled to 6 m/s and 40 rad/s, log_std_init 0 (ppo.yml's): J 5.46, 2.43, 1.83 at 1, 2, 3 M steps.
#     The objective prices the effort of the exploration noise itself: white noise of standard deviation 1 on the
#     [-1, 1] box is a step-to-step change of v of several m/s, v' of hundreds of m/s^2, and lambda P of the order of
#     the whole tracking error, so the gradient is spent on taming the noise.
#   0.01 s, the same actions, log_std_init -1.5: J 2.04, 0.577, 0.351 at 1, 2, 3 M steps, 5 times lower at 3 M.
#   0.02 s, the velocity map with the features, log_std_init -1.5 (below): J 1.22, 0.224, 0.185 at 1, 3, 5 M steps.
WMRSlip-v0:
  n_envs: 32
  n_timesteps: !!float 10e6
  policy: 'MlpPolicy'
  normalize: "dict(norm_obs=True, norm_reward=True)"
  env_wrapper:
    - wmr_train.action_map.VelocityAction:
        error_scale: 0.005
  env_kwargs:
    dt: 0.02
    max_episode_steps: 500
    reward:
      objective_lambda: !!float 1e-5
      objective_horizon: 500
  n_steps: 128
  batch_size: 1024
  gamma: 0.98
  gae_lambda: 0.95
  n_epochs: 10
  ent_coef: 0.0
  learning_rate: !!float 3e-4
  clip_range: 0.2
  policy_kwargs: "dict(net_arch=dict(pi=[128, 128], vf=[128, 128]), log_std_init=-1.5)"
