# No obstacles: every sonar reads max range.
world: empty
start: {x: 0, y: 0, heading_deg: 0}
