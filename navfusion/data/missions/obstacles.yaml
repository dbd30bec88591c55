# An obstacle field in a closed 16 m x 10 m arena, visited through two waypoints.
mission: obstacle-field
robot: {port: mock, baud: 9600}   # model: auto (the robot says), --model
world: obstacles
start: {x: 0, y: 0, heading_deg: 0}
waypoints:
  - {x: 6.5, y: -0.8, tolerance: 0.4}
  - {x: 13, y: 0, tolerance: 0.3}
limits: {max_speed: 0.4, max_turn_rate_deg: 100, timeout_s: 200}
fusion:
  method: dif
  controllers:
    goal:  {covariance: {law: constant, sigma_v: 0.05, sigma_w: 0.3}}
    avoid: {covariance: {law: inverse_distance, activation: 1.5}}
    planner: {}
