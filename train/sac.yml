# SAC hyperparameters for WMRSlip-v0, rl-baselines3-zoo format (`wmr train --algo sac --eval-dt 0.01`; or
#   python -m rl_zoo3.train --algo sac --env WMRSlip-v0 --gym-packages wmr_gym --conf-file train/sac.yml).
# Start: rl-zoo3's SAC entries for small continuous-control tasks (gamma 0.98, tau 0.02, buffer 3e5, batch 256,
# learning_starts 1e4, automatic entropy), on the objective reward (its return is minus the ranked J_lambda,
# lambda 1e-5); networks narrowed to 128 x 128 and 8 robots with 2 gradient steps per vector step (an update-to-data
# ratio of 1/4), which is what 2 CPU cores train in 30 minutes.
# The representation (docs/learning.md, "What an off-policy learner needs"): a control period of 0.02 s (10 s episodes
# of 500 periods; the agent then runs at the benchmark's 0.01 s, evaluated every period, wmr_train.agent.deployed_dt)
# and the velocity map with the errors in log scale (error_scale 5 mm, wmr_train.action_map.VelocityMap). Search
# (2026-12-24, SBX's SAC of the same hyperparameters, seed 0; J_lambda and IAE on 20 episodes of the training-time
# evaluation range, seeds 1,000,000+, at dt 0.01, deterministic policy), J at 50, 100, 150, 200, 250 k steps:
#   dt 0.01, the normalized box (this file before):   13.6, 7.19, 6.00, 10.2
#   dt 0.01 with the error features:                   10.0, 8.35
#   dt 0.02, the normalized box:                       6.64, 2.87, 1.92, 2.28, 1.50
#   dt 0.04, the normalized box:                       6.34, 5.57, 4.00, 3.56, 3.52
#   dt 0.04 with the error features:                   6.54
#   dt 0.02 with the error features (below):           1.88, 1.30, 0.657, 0.617, 0.426; at 500 k 0.105 (IAE 0.098,
#     P_avg 67). At 0.01 s a step moves the robot by a hundredth of its speed in metres, so one action's effect on the
#     return is small against the critic's error (the action gap of Tallec et al., ICML 2019, that shrinks with dt);
#     the features resolve the millimetres a tracker holds. Holding each action 2 periods at deployment instead of
#     evaluating every period: J 0.686 (P_avg 794) against 0.617 (P_avg 404) at 200 k.
WMRSlip-v0:
  n_envs: 8
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  normalize: "dict(norm_obs=True, norm_reward=False)"
  env_wrapper:
    - wmr_train.action_map.VelocityAction:
        error_scale: 0.005
  env_kwargs:
    dt: 0.02
    max_episode_steps: 500
    reward:
      objective_lambda: !!float 1e-5
      objective_horizon: 500
  learning_rate: !!float 7.3e-4
  buffer_size: 300000
  batch_size: 256
  learning_starts: 10000
  gamma: 0.98
  tau: 0.02
  train_freq: 1
  gradient_steps: 2
  ent_coef: 'auto'
  policy_kwargs: "dict(net_arch=[128, 128])"
