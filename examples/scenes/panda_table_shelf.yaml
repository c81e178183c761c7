# The Panda on a table, a shelf in front of it (all in the robot's base frame, metres
# and radians; pose: [x, y, z, roll, pitch, yaw]). Used by examples/08_collisions.py:
#   smm info panda --scene examples/scenes/panda_table_shelf.yaml --collisions
obstacles:
  - name: table              # its top is the base plane z = 0
    shape: box
    size: [1.4, 1.2, 0.04]
    pose: [0.3, 0.0, -0.02, 0.0, 0.0, 0.0]
  - name: shelf_back
    shape: box
    size: [0.02, 0.9, 0.9]
    pose: [0.82, 0.0, 0.45, 0.0, 0.0, 0.0]
  - name: shelf_low
    shape: box
    size: [0.3, 0.9, 0.02]
    xyz: [0.66, 0.0, 0.25]
  - name: shelf_high
    shape: box
    size: [0.3, 0.9, 0.02]
    xyz: [0.66, 0.0, 0.6]
  - name: post_left          # the shelf's side posts
    shape: cylinder
    radius: 0.015
    length: 0.9
    xyz: [0.52, 0.45, 0.45]
  - name: post_right
    shape: cylinder
    radius: 0.015
    length: 0.9
    xyz: [0.52, -0.45, 0.45]
