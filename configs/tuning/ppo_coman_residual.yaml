# Ablation of ppo_coman_timing: the same residual PPO around the shipped best constant on the robot
# (ComanPush-v0, same pushes 80-320 N, same PPO settings), without adaptive step timing and without
# the timing action (5 actions, fixed step duration): measures what the timing action adds.
name: ppo_coman_residual
algorithm: ppo
env: ipf_env/ComanPush-v0
env_kwargs: {push_force_range: [80.0, 320.0], log_range: 1.0, adjusted_weights: strategies}
action_offset: best-constant
n_envs: 2
total_timesteps: 60000
seed: 0
net_arch: [64, 64]
checkpoint_freq: 8192
eval: {n_episodes: 24, freq: 16384, seed: 100000}
ppo: {n_steps: 1024, batch_size: 256, n_epochs: 10, learning_rate: 3.0e-4, gamma: 0.99,
      gae_lambda: 0.95, clip_range: 0.2, ent_coef: 0.0, log_std_init: -1.0}
