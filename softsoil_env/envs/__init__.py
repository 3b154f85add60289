"""The Gymnasium environments over the physics: the task (observation, reward, episode end),
the episode spec, the batch that advances many episodes together, the 8x8 envs, the single-wheel
rig env, the stable-baselines3 adapter and the renderer."""
