spec:
  control: modes
  inflation: true
  history: 20
  net_arch:
  - 128
  - 128
  activation: tanh
  privileged_critic: true
  log_std_init: -1.0
  modes:
  - 0.06
  - 0.1
  - 0.2
  - 1.0
  default_mode: 1
  default_prob: 0.7
  decision_steps: 10
mix:
  groups: 12
  envs_per_group: 8
  regroup_every: 8
  shares:
    randomised: 3.0
    preset: 2.0
    mixed: 1.0
    hill: 2.0
    tow: 2.0
    benchmark: 2.0
  inflation: true
  env_kwargs:
    slip_weight: 0.0
    energy_weight: 0.0
    stuck_penalty: 20.0
    stuck_min_time: 10.0
ppo:
  learning_rate: 0.0003
  num_steps: 320
  num_minibatches: 4
  update_epochs: 8
  gamma: 0.998
  gae_lambda: 0.95
  clip_coef: 0.2
  ent_coef: 0.005
  vf_coef: 0.5
  max_grad_norm: 0.5
  target_kl: null
seed: 22
total_timesteps: 4000000
checkpoint_every: 25
