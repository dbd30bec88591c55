# The kerb world with the sonars only: they cannot see the kerb.
mission: kerb-sonar-only
robot: {port: mock, baud: 9600, model: p2dx}
world: kerb.yaml
start: {x: 0, y: 0, heading_deg: 0}
goal: {x: 5, y: 0, tolerance: 0.3}
limits: {max_speed: 0.4, timeout_s: 80}
