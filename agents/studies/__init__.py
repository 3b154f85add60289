"""Physics studies driven from the command line: the paper's stepped-torque study, the
single-wheel rig and the vehicle checks (coast-down, top speed)."""
