# RL Baselines3 Zoo hyperparameters (SAC) for the registered environments: the values of
# configs/tuning/sac.yaml in the zoo's format. Use:
#   python -m rl_zoo3.train --algo sac --env ipf_env/IPFPush-v0 --gym-packages ipf_env -conf PATH/sac.yml
ipf_env/IPFPush-v0:
  n_envs: 2
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'
  env_kwargs: {push_force_range: [0.0, 250.0], log_range: 1.0, adjusted_weights: strategies}
  learning_rate: !!float 3e-4
  buffer_size: 200000
  batch_size: 256
  gamma: 0.99
  learning_starts: 2000
  train_freq: 1
  policy_kwargs: "dict(net_arch=[64, 64])"

ipf_env/IPFPushPointFeet-v0:
  n_envs: 2
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'
  env_kwargs: {push_force_range: [0.0, 200.0], log_range: 2.0, adjusted_weights: strategies}
  learning_rate: !!float 3e-4
  buffer_size: 200000
  batch_size: 256
  gamma: 0.99
  learning_starts: 2000
  train_freq: 1
  policy_kwargs: "dict(net_arch=[64, 64])"
