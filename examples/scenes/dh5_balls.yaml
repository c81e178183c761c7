# Two balls that cut each of dh5's two self-motion manifolds at [0.85, 0, 0.3] m in two:
#   smm atlas dh5 --target 0.85 0 0.3 --all-components --scene examples/scenes/dh5_balls.yaml --no-self-collision
obstacles:
  - {name: ball0, shape: sphere, radius: 0.061, pose: [0.126, 0.067, 0.033, 0, 0, 0]}
  - {name: ball1, shape: sphere, radius: 0.061, pose: [0.126, -0.067, 0.033, 0, 0, 0]}
