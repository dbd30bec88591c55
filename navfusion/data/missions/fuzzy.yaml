# The fuzzy covariance law (docs/fusion.md §4.3) with its rule bases written out: down the 2 m
# corridor to a goal 0.3 m off the centre line. The corridor controller centres the robot
# while the goal is far or on the line, and falls silent as the off-centre goal comes near, so
# the goal controller can steer onto it. Run: navfusion sim missions/fuzzy.yaml
mission: fuzzy
robot: {port: mock, baud: 9600}   # model: auto (the robot says), --model
world: corridor
start: {x: 0, y: 0, heading_deg: 0}
goal:  {x: 10, y: 0.3, tolerance: 0.2}
limits: {max_speed: 0.5, max_turn_rate_deg: 100, timeout_s: 90}
fusion:
  method: dif
  controllers:
    goal:
      covariance:
        law: fuzzy
        sigma_v: 0.05
        sigma_w: 0.3
        rules:                  # data, never executed; `then` scales 1/sigma^2 per channel
          - {if: {goal_distance: near}, then: {v: 1, w: 1}}
          - {if: {goal_bearing_deg: ahead}, then: {v: 1, w: 1}}
          - {if: {goal_distance: [mid, far], goal_bearing_deg: aside}, then: {v: 0.3, w: 1}}
          - {if: {goal_distance: [mid, far], goal_bearing_deg: behind}, then: {v: 0, w: 1}}
          - {if: {front: near, progress: stalled}, then: {w: 0.3}, weight: 0.5}
    avoid: {covariance: {law: inverse_distance}}
    corridor:
      covariance:
        law: fuzzy
        sigma_v: 0.2            # the corridor's weak opinion on v, as in its estimator law
        rules:
          - {if: {goal_offset: centred, goal_distance: [mid, far]}, then: {v: 1, w: 1}}
          - {if: {goal_offset: beside, goal_distance: [near, mid]}, then: {v: 0, w: 0}}
          - {if: {goal_offset: beside, goal_distance: far}, then: {v: 1, w: 1}}
          - {if: {goal_distance: near}, then: {v: 0, w: 0}}
        terms:                  # [a, b, c, d] in the input's unit (m)
          goal_distance: {near: [-.inf, -.inf, 0.5, 1.5], mid: [0.5, 1.5, 3, 5], far: [3, 5, .inf, .inf]}
