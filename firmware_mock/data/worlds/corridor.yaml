# A long straight corridor, 2 m wide (walls at y = -1 and y = +1), 30 m long, closed ends.
world: corridor
start: {x: 0, y: 0, heading_deg: 0}
goal: {x: 28, y: 0}
walls:
  - [[-1, -1], [30, -1]]
  - [[-1, 1], [30, 1]]
  - [[-1, -1], [-1, 1]]
  - [[30, -1], [30, 1]]
