# Start 0.265 m beside a wall (axle to wall), facing away from the goal: turning round in place
# swings the rear corners (0.324 m from the axle) into the wall.
world: facing-away
walls:
  - [[-5, -5], [7, -5]]
  - [[7, -5], [7, 5]]
  - [[7, 5], [-5, 5]]
  - [[-5, 5], [-5, -5]]
  - [[-3, 0.265], [3, 0.265]]
start: {x: 0, y: 0, heading_deg: 181}
goal: {x: 2.25, y: -0.4}
