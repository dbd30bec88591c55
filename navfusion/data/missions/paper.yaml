# The seed paper's experiment (Figure 6): start at (0 m, 0 m), reach (15 m, 5 m) through a
# corridor with obstacles and a room with more obstacles. Runs against the mock robot in the
# built-in world "paper"; on a real robot pass --port /dev/ttyUSB0 (the world is then unused).
mission: paper-experiment
robot: {port: mock, baud: 9600}   # port: --port; model: auto (the robot says), --model
world: paper                                   # built-in world, or a path relative to this file
start: {x: 0, y: 0, heading_deg: 0}
goal:  {x: 15, y: 5, tolerance: 0.2}
limits: {max_speed: 0.5, max_turn_rate_deg: 100, timeout_s: 240}
fusion:
  method: dif                                  # dif | kf | switching | priority | average
  controllers:
    goal:     {covariance: {law: constant, sigma_v: 0.05, sigma_w: 0.3}}
    avoid:    {covariance: {law: inverse_distance, activation: 1.5}}
    corridor: {covariance: {law: estimator}}
    planner:  {}
log: null                                      # or a path, e.g. paper.jsonl (relative to this file)
