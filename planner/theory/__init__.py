"""The theory layer: the paper's quantities (``formulation``), analytic reactionless paths, the
vibration-suppression law, the one-state analysis and the coupling maps."""
