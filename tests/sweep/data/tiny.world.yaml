# A short corridor for the sweep tests: 2.4 m wide, the goal 2.5 m ahead.
world: tiny
walls:
  - [[-1, -1.2], [4, -1.2]]
  - [[-1, 1.2], [4, 1.2]]
  - [[-1, -1.2], [-1, 1.2]]
  - [[4, -1.2], [4, 1.2]]
