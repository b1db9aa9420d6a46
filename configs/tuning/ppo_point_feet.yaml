# PPO weight scheduler for the point-foot IPF (physical point contact), stepping in place
# with T = 0.2 s, random pushes of 0-200 N in any direction at 1.5-3.5 s. With Table II's
# point-feet weights the soft CoP asks for CoPs a point cannot produce and the IPF falls
# even unpushed; the scheduler may change each strategy group's weights by 10^[-2, 2].
name: ppo_point_feet
algorithm: ppo
env: ipf_env/IPFPushPointFeet-v0
env_kwargs: {push_force_range: [0.0, 200.0], log_range: 2.0, adjusted_weights: strategies}
# residual scheduling around the best constant vector (python -m tuning.best_constant)
action_offset: best-constant
n_envs: 2
total_timesteps: 300000
seed: 0
net_arch: [64, 64]
checkpoint_freq: 8192
eval: {n_episodes: 24, freq: 16384, seed: 100000}
ppo: {n_steps: 1024, batch_size: 256, n_epochs: 10, learning_rate: 3.0e-4, gamma: 0.99,
      gae_lambda: 0.95, clip_range: 0.2, ent_coef: 0.0, log_std_init: -1.5}
