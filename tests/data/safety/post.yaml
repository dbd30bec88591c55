# A 0.2 m square post in a closed room (hand-made). The robot starts with the post 0.45 m off
# its right front, heading away from the goal: turning right swings the front corner into the
# post and forward leads away; the safety filter holds the robot unless it backs off first
# (docs/safety.md "Escape"; tests/safety/test_sim_escape.py).
world: post
walls:
  - [[0.0, 0.0], [12.0, 0.0]]
  - [[12.0, 0.0], [12.0, 6.0]]
  - [[12.0, 6.0], [0.0, 6.0]]
  - [[0.0, 6.0], [0.0, 0.0]]
  - [[5.79, 1.59], [5.99, 1.59]]
  - [[5.99, 1.59], [5.99, 1.79]]
  - [[5.99, 1.79], [5.79, 1.79]]
  - [[5.79, 1.79], [5.79, 1.59]]
start: {x: 5.44, y: 1.66, heading_deg: 73}
goal: {x: 8.826, y: 1.0}
