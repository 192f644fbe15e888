# Every real-suite mesh (models/real/, open, multi-shell, Y-up, cm: as shipped) executed on the
# simulator at its best convex and best constriction grasp (past candidates the arm cannot reach
# or that collide on the way in), lifted, held and turned by a torque until it slips.
# scripts/sim_real.py runs it and writes docs/sim_real.md.
name: real-suite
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
  - mesh: real/medicoscopia_bottle
  - mesh: real/medicoscopia_bottle2
  - mesh: real/candle
  - mesh: real/vase2
  - mesh: real/creamer
  - mesh: real/cocktailGlass
  - mesh: real/plasticCup
  - mesh: real/woodToy
  - mesh: real/spray-bottle
  - mesh: real/bottle_a
  - mesh: real/bottle_b
  - mesh: real/flacon
  - mesh: real/wine_bottle_b
  - mesh: real/glass_a
  - mesh: real/glass_b
  - mesh: real/coffee_mug
  - mesh: real/coffee_cup
  - mesh: real/cosmetics_pot
  - mesh: real/cupcake
  - mesh: real/lipstick
  - mesh: real/thermometer
  - mesh: real/flashlight
  - mesh: real/screwdriver
  - mesh: real/medicine_box
  - mesh: real/rubiks_cube
  - mesh: real/sugar_box
  - mesh: real/soap_dispenser
