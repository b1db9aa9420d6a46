# RL Baselines3 Zoo hyperparameters (PPO) for the registered environments: the values of
# configs/tuning/ppo.yaml and ppo_point_feet.yaml (the shipped schedulers' training), in the
# zoo's format. Use:
#   python -m rl_zoo3.train --algo ppo --env ipf_env/IPFPush-v0 --gym-packages ipf_env \
#       -conf "$(python -c 'import tuning, pathlib; print(pathlib.Path(tuning.__file__).parent / "configs/rl_zoo/ppo.yml")')"
ipf_env/IPFPush-v0:
  n_envs: 2
  n_timesteps: !!float 3e5
  policy: 'MlpPolicy'
  env_kwargs: {push_force_range: [0.0, 250.0], log_range: 1.0, adjusted_weights: strategies}
  n_steps: 1024
  batch_size: 256
  n_epochs: 10
  learning_rate: !!float 3e-4
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-1.0)"

ipf_env/IPFPushPointFeet-v0:
  n_envs: 2
  n_timesteps: !!float 3e5
  policy: 'MlpPolicy'
  env_kwargs: {push_force_range: [0.0, 200.0], log_range: 2.0, adjusted_weights: strategies}
  n_steps: 1024
  batch_size: 256
  n_epochs: 10
  learning_rate: !!float 3e-4
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-1.5)"

ipf_env/ComanPush-v0:  # configs/tuning/ppo_coman.yaml
  n_envs: 2
  n_timesteps: !!float 2e5
  policy: 'MlpPolicy'
  env_kwargs: {push_force_range: [0.0, 250.0], log_range: 1.0, adjusted_weights: strategies}
  n_steps: 1024
  batch_size: 256
  n_epochs: 10
  learning_rate: !!float 3e-4
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-1.0)"
