# The drive-only generalist (agents/policies/generalist): PPO over the whole range the LAV envs
# accept (agents.training.task_mix), a network over the observation history setting the target slips of
# the slip controller's PI (agents.controllers.generalist). Trained by:
#   python -m agents.training.train_generalist --config configs/agents/generalist.yaml --out runs/generalist
# Plain data only (lists of ints, names): docs/experiments.md has what was tried.
seed: 11
total_timesteps: 3000000
checkpoint_every: 25
spec:
  control: setpoint
  inflation: false
  history: 20
  net_arch: [128, 128]
  activation: tanh
  privileged_critic: true
  log_std_init: -1.0
mix:
  groups: 12
  envs_per_group: 8
  regroup_every: 8
  shares: {randomised: 3.0, preset: 2.0, mixed: 1.0, hill: 2.0, tow: 2.0, benchmark: 2.0}
  env_kwargs: {slip_weight: 0.0, energy_weight: 0.02, stuck_penalty: 20.0, stuck_min_time: 10.0}
ppo:
  learning_rate: 0.0003
  num_steps: 128
  num_minibatches: 8
  update_epochs: 5
  gamma: 0.995
  gae_lambda: 0.95
  clip_coef: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
