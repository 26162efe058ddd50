"""PyBullet world, Franka Panda, RGB-D cameras, motion planner and procedural assets."""
