# Residual PPO scheduler on ComanVersatile-v0 (the robot under randomised payload, link masses,
# friction, torque limits, damping, floor tilt, sensor noise and latency; 1-2 pushes of 0-140 N
# for 0.05-0.2 s): adaptive step timing with the timing action, the policy adding to the shipped
# robust best constant (CMA-ES over the same distribution, the same 6 actions).
# Selection rule (committed before the held-out evaluation): the EvalCallback's best model on the
# 48 episodes seeded from 100000 (disjoint from training, from the CMA-ES seeds 0..95 and from
# the held-out evaluation at 1000000+), at most 2 hours of training on 2 cores.
name: ppo_versatile
algorithm: ppo
env: ipf_env/ComanVersatile-v0
env_kwargs: {nmpc: finite_feet_timing, adjust_timing: true, log_range: 1.0, adjusted_weights: strategies}
action_offset: best-constant
n_envs: 2
total_timesteps: 1000000
seed: 0
net_arch: [64, 64]
checkpoint_freq: 16384
eval: {n_episodes: 48, freq: 32768, seed: 100000}
ppo: {n_steps: 2048, batch_size: 512, n_epochs: 10, learning_rate: 3.0e-4, gamma: 0.99,
      gae_lambda: 0.95, clip_range: 0.2, ent_coef: 0.0, log_std_init: -1.0}
