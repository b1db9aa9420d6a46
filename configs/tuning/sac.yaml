# SAC variant of ppo.yaml.
name: sac_ipf
algorithm: sac
env: ipf_env/IPFPush-v0
env_kwargs: {push_force_range: [0.0, 250.0], log_range: 1.0, adjusted_weights: strategies}
n_envs: 2
total_timesteps: 100000
seed: 0
net_arch: [64, 64]
checkpoint_freq: 8192
eval: {n_episodes: 24, freq: 16384, seed: 100000}
sac: {learning_rate: 3.0e-4, buffer_size: 200000, batch_size: 256, gamma: 0.99, learning_starts: 2000, train_freq: 1}
