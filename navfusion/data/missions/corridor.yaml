# Drive down a 2 m wide, 30 m long corridor: the corridor-centering controller keeps the robot
# in the middle while the goal controller pulls it to the far end.
mission: corridor
robot: {port: mock, baud: 9600}
world: corridor
start: {x: 0, y: 0.3, heading_deg: 10}
goal:  {x: 27, y: 0, tolerance: 0.3}
limits: {max_speed: 0.5, max_turn_rate_deg: 100, timeout_s: 150}
fusion:
  method: dif
  controllers:
    goal:     {covariance: {law: constant, sigma_v: 0.05, sigma_w: 0.3}}
    avoid:    {covariance: {law: inverse_distance, activation: 1.0}}
    corridor: {k_theta: 1.0, covariance: {law: estimator}}
    planner:  {}
