# ppo_coman_timing.yaml with finite_feet_timing_next (the next step re-timed too) under the policy.
# Residual PPO scheduler on the MuJoCo COMAN with adaptive step timing and the timing action
# (ComanPush-v0, finite feet, stepping in place, whole-body QP): the policy adds to the shipped best
# constant (its 5 weight groups) and to u = 0.5 for the timing action (the NMPC shortens a step only
# when its plan needs more than 10 cm of CoP slack); random pushes of 80-320 N, the band in which
# recovery is decided, in any direction at 1.5-3.5 s.
name: ppo_coman_timing_next
algorithm: ppo
env: ipf_env/ComanPush-v0
env_kwargs: {nmpc: finite_feet_timing_next, adjust_timing: true, push_force_range: [80.0, 320.0],
             log_range: 1.0, adjusted_weights: strategies}
action_offset: [-0.32534196972846985, -0.1826465129852295, 0.4550788700580597, 0.02353234402835369,
                -0.7684641480445862, 0.5]
n_envs: 2
total_timesteps: 120000
seed: 0
net_arch: [64, 64]
checkpoint_freq: 8192
eval: {n_episodes: 24, freq: 16384, seed: 100000}
ppo: {n_steps: 1024, batch_size: 256, n_epochs: 10, learning_rate: 3.0e-4, gamma: 0.99,
      gae_lambda: 0.95, clip_range: 0.2, ent_coef: 0.0, log_std_init: -1.0}
