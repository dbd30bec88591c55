# A U open toward the robot with the goal behind it (bench/safety_worlds.py u_trap, world
# seed 12, world 1). With switching fusion and seed 2 the robot stands still for more than
# 10 s next to the arm's end, which then sits in a cone gap: a memory that forgot by time
# alone let the next spin hit it.
world: u-trap
walls:
  - [[-5, -5], [7, -5]]
  - [[7, -5], [7, 5]]
  - [[7, 5], [-5, 5]]
  - [[-5, 5], [-5, -5]]
  - [[0.5191033256756579, -0.9630387842970257], [1.8954087675876488, -0.9630387842970257]]
  - [[1.8954087675876488, -0.9630387842970257], [1.8954087675876488, 0.9630387842970257]]
  - [[1.8954087675876488, 0.9630387842970257], [0.5191033256756579, 0.9630387842970257]]
start: {x: -1.5, y: -0.1692530975940053, heading_deg: 13.315149360715694}
goal: {x: 3.430756287489426, y: -0.49380601901064214}
