# The seed paper's experiment, reconstructed: start at (0, 0) heading 0 in a 3 m wide
# corridor stretch, leave it at x = 8 into a room, goal area around (15 m, 5 m).
# Obstacles stand in the way in the corridor and in the room; the goal and a 1 m disc
# around it are free and reachable.
world: paper
start: {x: 0, y: 0, heading_deg: 0}
goal: {x: 15, y: 5}
walls:
  - [[-1, -1.5], [17, -1.5]]   # corridor floor side, continues as the room's south wall
  - [[-1, 1.5], [8, 1.5]]      # corridor north wall
  - [[-1, -1.5], [-1, 1.5]]    # corridor back end
  - [[8, 1.5], [8, 7]]         # room west wall
  - [[8, 7], [17, 7]]          # room north wall
  - [[17, 7], [17, -1.5]]      # room east wall
boxes:
  - {center: [3.5, 0.45], size: [0.6, 0.6], heading_deg: 0}    # in the corridor, on the path
  - {center: [6.0, -0.7], size: [0.6, 0.6], heading_deg: 0}
  - {center: [11.0, 1.2], size: [0.8, 0.4], heading_deg: 30}
circles:
  - {center: [10.0, 3.0], radius: 0.3}
  - {center: [12.5, 3.5], radius: 0.35}
  - {center: [13.5, 5.8], radius: 0.25}
