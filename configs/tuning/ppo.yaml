# PPO weight scheduler on the reduced IPF plant (fast env), stepping in place, random pushes
# of 0-250 N in any direction at 1.5-3.5 s. Action: the 5 strategy groups of Table II
# weights, each x 10^[-1, 1].
name: ppo_ipf
algorithm: ppo
env: ipf_env/IPFPush-v0
env_kwargs: {push_force_range: [0.0, 250.0], log_range: 1.0, adjusted_weights: strategies}
n_envs: 2
total_timesteps: 300000
seed: 0
net_arch: [64, 64]
checkpoint_freq: 8192
eval: {n_episodes: 24, freq: 16384, seed: 100000}
ppo: {n_steps: 1024, batch_size: 256, n_epochs: 10, learning_rate: 3.0e-4, gamma: 0.99,
      gae_lambda: 0.95, clip_range: 0.2, ent_coef: 0.0, log_std_init: -1.0}
