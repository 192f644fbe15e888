# The demo (`quadgrasp demo`): the nine bundled objects, each grasped at its best convex and at
# its best constriction grasp (past candidates the arm cannot reach or that collide on the way
# in), lifted, held, then turned by a torque about the grasp axis ramped until the object slips.
#
# Grip force: 10 N per finger for every grasp. The paper's stability index is per unit grip
# force ("the higher the index, the less force the gripper needs"), so its claim is tested at
# equal force. Pressed to the planner's 2 mm pad depth instead (grip_force_n: 0), a convex grasp
# squeezes much harder than a constriction grasp (larger contact patches: 26-100 N against
# 4-41 N), and sustains more torque; sim/README.md and docs/sim.md have both.
name: demo
seed: 1
trial:
  grip_force_n: 10
  hold_time_s: 1.0
  disturb: torque
  disturb_rate: 0.2
select:
  - best: convex
  - best: constriction
objects:
  - mesh: bowl
  - mesh: pet_bottle_1
  - mesh: duck
  - mesh: teapot
  - mesh: cat
  - mesh: pet_bottle_2
  - mesh: tokkuri
  - mesh: salt_shaker
  - mesh: squeeze_bottle
