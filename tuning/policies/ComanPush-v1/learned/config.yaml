name: ppo_versatile
algorithm: ppo
env: ipf_env/ComanVersatile-v0
env_kwargs:
  nmpc: finite_feet_timing
  adjust_timing: true
  log_range: 1.0
  adjusted_weights: strategies
n_envs: 2
total_timesteps: 1000000
seed: 0
net_arch:
- 64
- 64
action_offset: best-constant
checkpoint_freq: 16384
init_policy: null
eval:
  n_episodes: 48
  freq: 32768
  seed: 100000
ppo:
  n_steps: 2048
  batch_size: 512
  n_epochs: 10
  learning_rate: 0.0003
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  log_std_init: -1.0
sac:
  learning_rate: 0.0003
  buffer_size: 200000
  batch_size: 256
  gamma: 0.99
  learning_starts: 2000
  train_freq: 1
