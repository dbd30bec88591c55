# Sweep tests: the robot starts facing away from the goal (no meta: the sweep measures it).
mission: tiny-turn
robot: {port: mock, baud: 9600, model: p2dx}
world: tiny.world.yaml
start: {x: 0.5, y: 0, heading_deg: 170}
goal: {x: 2.5, y: -0.3, tolerance: 0.3}
limits: {max_speed: 0.5, max_turn_rate_deg: 100, timeout_s: 20}
