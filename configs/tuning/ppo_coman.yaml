# PPO weight scheduler on the MuJoCo COMAN (finite feet, stepping in place), random pushes
# of 0-250 N in any direction at 1.5-3.5 s (the whole-body QP, the default tracker, steps from t = 0;
# with the servos the gait starts at 1.2 s).
name: ppo_coman
algorithm: ppo
env: ipf_env/ComanPush-v0
env_kwargs: {push_force_range: [0.0, 250.0], log_range: 1.0, adjusted_weights: strategies}
n_envs: 2
total_timesteps: 200000
seed: 0
net_arch: [64, 64]
checkpoint_freq: 8192
eval: {n_episodes: 16, freq: 16384, seed: 100000}
ppo: {n_steps: 1024, batch_size: 256, n_epochs: 10, learning_rate: 3.0e-4, gamma: 0.99,
      gae_lambda: 0.95, clip_range: 0.2, ent_coef: 0.0, log_std_init: -1.0}
