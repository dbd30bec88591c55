# Sweep tests: a few seconds of simulated time.
mission: tiny
robot: {port: mock, baud: 9600, model: p2dx}
world: tiny.world.yaml
start: {x: 0, y: 0, heading_deg: 20}
goal: {x: 2.5, y: 0.3, tolerance: 0.3}
limits: {max_speed: 0.5, max_turn_rate_deg: 100, timeout_s: 20}
meta: {family: tiny, shortest_path_m: 2.518}
