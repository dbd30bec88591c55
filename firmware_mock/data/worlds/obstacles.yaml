# An obstacle field in a closed 16 m x 10 m arena; start at the west end, goal at the east.
world: obstacles
start: {x: 0, y: 0, heading_deg: 0}
goal: {x: 13, y: 0}
walls:
  - [[-2, -5], [14, -5]]
  - [[14, -5], [14, 5]]
  - [[14, 5], [-2, 5]]
  - [[-2, 5], [-2, -5]]
boxes:
  - {center: [2.5, 0.2], size: [0.5, 0.5], heading_deg: 0}
  - {center: [5.0, -1.5], size: [1.0, 0.4], heading_deg: 45}
  - {center: [7.5, 1.0], size: [0.6, 0.6], heading_deg: 20}
  - {center: [10.0, -0.8], size: [0.5, 1.2], heading_deg: 0}
circles:
  - {center: [4.0, 1.8], radius: 0.3}
  - {center: [6.0, 0.5], radius: 0.25}
  - {center: [8.5, -2.0], radius: 0.4}
  - {center: [9.0, 2.5], radius: 0.3}
  - {center: [11.5, 1.0], radius: 0.35}
  - {center: [3.0, -2.5], radius: 0.3}
