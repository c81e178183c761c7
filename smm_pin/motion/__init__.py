"""Motion on self-motion manifolds: tool-path planning over every component (:mod:`.plan`)."""
