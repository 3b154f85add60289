"""Training: the YAML schema, SB3 PPO/SAC runs with checkpoints and resume, behaviour cloning,
single-file PPO, Ray Tune sweeps and the RLlib adapter."""
