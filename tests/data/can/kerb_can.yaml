# The kerb world with the CAN board: five low ToF sensors across the front.
mission: kerb-can
robot: {port: mock, baud: 9600, model: p2dx}
world: kerb.yaml
start: {x: 0, y: 0, heading_deg: 0}
goal: {x: 5, y: 0, tolerance: 0.3}
limits: {max_speed: 0.4, timeout_s: 80}
can:
  interface: socketcan
  channel: can0
  bitrate: 500000
  sensors:
    - {id: 0, x: 0.26, y: 0.0, heading_deg: 0}
    - {id: 1, x: 0.24, y: 0.12, heading_deg: 25}
    - {id: 2, x: 0.24, y: -0.12, heading_deg: -25}
    - {id: 3, x: 0.2, y: 0.17, heading_deg: 60}
    - {id: 4, x: 0.2, y: -0.17, heading_deg: -60}
