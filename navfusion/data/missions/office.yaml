# The office map (firmware_mock/data/maps/office.map, docs/maps.md): from RobotHome in the
# corridor to a named room. The global planner's path is the goal controller's moving goal;
# obstacle avoidance acts only close in (0.7 m), so it does not push the robot out of a door
# the path goes through; corridor centering is off (the path already keeps to the middle).
mission: office
robot: {port: mock, baud: 9600}   # model: auto (the robot says), --model
map: office
goal: {name: lab, tolerance: 0.2}
limits: {max_speed: 0.5, max_turn_rate_deg: 100, timeout_s: 240}
fusion:
  method: dif
  controllers:
    goal:     {covariance: {law: constant, sigma_v: 0.05, sigma_w: 0.15}}
    avoid:    {covariance: {law: inverse_distance, sigma_v: 0.05, sigma_w: 0.3, activation: 0.7,
                            d_min: 0.15, length: 1.0}}
    corridor: {enabled: false}
