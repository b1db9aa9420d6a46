# The robot's scheduler fine-tuned from the IPF pre-training (ppo_ipf_timing_pretrain): the env,
# offset and PPO of ppo_coman_timing, started from the pre-trained policy.
name: ppo_coman_timing_from_ipf
algorithm: ppo
env: ipf_env/ComanPush-v0
env_kwargs: {nmpc: finite_feet_timing, adjust_timing: true, push_force_range: [80.0, 320.0],
             log_range: 1.0, adjusted_weights: strategies}
action_offset: [-0.32534196972846985, -0.1826465129852295, 0.4550788700580597, 0.02353234402835369,
                -0.7684641480445862, 0.5]
init_policy: runs/tuning/ppo_ipf_timing_pretrain/policy.zip
n_envs: 2
total_timesteps: 100000
seed: 2
net_arch: [64, 64]
checkpoint_freq: 8192
eval: {n_episodes: 24, freq: 16384, seed: 100000}
ppo: {n_steps: 1024, batch_size: 256, n_epochs: 10, learning_rate: 3.0e-4, gamma: 0.99,
      gae_lambda: 0.95, clip_range: 0.2, ent_coef: 0.0, log_std_init: -1.0}
