# A kerb across the way to the goal, below the sonar plane: the sonars never see it, the body
# hits it, the CAN board's low time-of-flight sensors do see it (docs/can.md).
world: kerb
walls:
  - [[-1, -2.5], [7, -2.5]]
  - [[7, -2.5], [7, 2.5]]
  - [[7, 2.5], [-1, 2.5]]
  - [[-1, 2.5], [-1, -2.5]]
boxes:
  - {center: [2.5, 0.25], size: [0.3, 0.5], low: true}
start: {x: 0, y: 0, heading_deg: 0}
goal: {x: 5, y: 0}
