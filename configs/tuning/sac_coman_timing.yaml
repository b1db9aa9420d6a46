# SAC counterpart of ppo_coman_timing (the shipped ComanPush-v0 scheduler's run): the same env,
# residual offset (the best constant's 5 weight groups and u = 0.5 for the timing action), pushes,
# seed, network and step budget, with SAC in place of PPO; measures SAC against PPO on the robot.
name: sac_coman_timing
algorithm: sac
env: ipf_env/ComanPush-v0
env_kwargs: {nmpc: finite_feet_timing, adjust_timing: true, push_force_range: [80.0, 320.0],
             log_range: 1.0, adjusted_weights: strategies}
action_offset: [-0.32534196972846985, -0.1826465129852295, 0.4550788700580597, 0.02353234402835369,
                -0.7684641480445862, 0.5]
n_envs: 2
total_timesteps: 120000
seed: 0
net_arch: [64, 64]
checkpoint_freq: 8192
eval: {n_episodes: 24, freq: 16384, seed: 100000}
sac: {learning_rate: 3.0e-4, buffer_size: 200000, batch_size: 256, gamma: 0.99, learning_starts: 2000, train_freq: 1}
