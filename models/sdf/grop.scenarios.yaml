# Named GROP scenarios. Each entry is a grop_drake.world.scenario.Scenario; unspecified fields keep
# their defaults. Select one with --scenario_name, override with --scenario_text.

# The default world: the banquet hall, with the defaults calibrated on the paper's baselines
# (place-setting targets 0.20-0.45 m in from the edge, 3-10 chairs, sigma_xy = 0.05 m, the
# baselines' "close" = 0.85 m; BUILD-notes.md, "World calibration").
banquet:
  directives:
  - add_directives:
      file: package://grop_drake/banquet_hall.dmd.yaml

# The world before the calibration (issues 2-6): uniform targets on the table top, landing
# noise 0.10 m, the baselines' "close" = the measured maximum reach 1.05 m.
banquet_original:
  directives:
  - add_directives:
      file: package://grop_drake/banquet_hall.dmd.yaml
  targets:
    placement: uniform
  noise:
    sigma_xy: 0.10
  baselines:
    reach_radius: 1.05

# Same world with people seated on some chairs (the paper's dynamic obstacles).
banquet_people:
  directives:
  - add_directives:
      file: package://grop_drake/banquet_hall.dmd.yaml
  environment:
    people_probability: 0.4

# Exact base placement (no noise): feasibility heatmaps become binary.
banquet_no_noise:
  directives:
  - add_directives:
      file: package://grop_drake/banquet_hall.dmd.yaml
  noise:
    kind: none

# The same hall with the banquet table moved by (+0.8, +0.4) m: chairs, targets, sides and
# images all follow the table read from the plant (tests/test_scenario_world.py).
banquet_shifted:
  directives:
  - add_model:
      name: floor
      file: package://grop_drake/floor.sdf
  - add_weld:
      parent: world
      child: floor::floor_link
  - add_model:
      name: banquet_table
      file: package://grop_drake/banquet_table.sdf
  - add_weld:
      parent: world
      child: banquet_table::table_link
      X_PC:
        translation: [0.8, 0.4, 0.0]
  - add_model:
      name: loading_table
      file: package://grop_drake/loading_table.sdf
  - add_weld:
      parent: world
      child: loading_table::table_link
      X_PC:
        translation: [-1.2, -3.05, 0.0]

# Loading demo (experiments/loading_demo.py): the paper's Fig. 5 real-robot scene in sim. An
# object on a small table with two loading sides, south (near the start, partly blocked by a
# box in T1) and east (a long detour around two walls); the robot starts far away in the
# south-west; cost = distance / 0.6 m/s. T1 has the obstacle, T2 is the same without it.
loading_demo_t1:
  banquet_table: object_table
  loading_table: object_table
  directives:
  - add_directives:
      file: package://grop_drake/loading_demo.dmd.yaml
  - add_directives:
      file: package://grop_drake/loading_demo_obstacle.dmd.yaml
  robot_start: [-3.5, -3.2, 0.0]
  loading_poses:
    south: [-0.3, -0.75, 0.77]
    east: [1.2, -0.12, 3.141592653589793]
  environment:
    min_chairs: 0
    max_chairs: 0
  navigation:
    velocity: 0.6

loading_demo_t2:
  banquet_table: object_table
  loading_table: object_table
  directives:
  - add_directives:
      file: package://grop_drake/loading_demo.dmd.yaml
  robot_start: [-3.5, -3.2, 0.0]
  loading_poses:
    south: [-0.3, -0.75, 0.77]
    east: [1.2, -0.12, 3.141592653589793]
  environment:
    min_chairs: 0
    max_chairs: 0
  navigation:
    velocity: 0.6

# Issue 20 (worlds where geometry is not enough): the default hall with clutter on the banquet
# table inside the arm's workspace -- a glass at the diner's right of 80 % of the place
# settings, 2-4 centrepieces on the centre line. It blocks the gripper and the arm's links
# from some stances (not the base), so a rule that models only the chairs cannot see it; the
# camera does. Defined before any GROP or FCN number for it (BUILD-notes.md, "Issue 20b").
banquet_tabletop:
  directives:
  - add_directives:
      file: package://grop_drake/banquet_hall.dmd.yaml
  tabletop:
    glass_probability: 0.8
    centrepieces: [2, 4]

# Issue 20 (worlds where geometry is not enough), second family: guests at the table. Most
# chairs are taken (70 %), pulled in (seat 0.30-0.55 m from the edge), by guests in varied
# postures -- upright, leaning in on their forearms, reaching across to a neighbour's setting,
# turned sideways with their legs in the gap, standing behind their chair -- with bags behind
# some chairs and up to two serving carts parked at free seat slots. The people's arms, heads
# and shoulders stand where the UR5e's arm passes (above the base's obstacle band), so a rule
# that models the base footprint alone cannot see them; the camera does. Defined before any
# GROP or FCN number for it (BUILD-notes.md, "Issue 20c").
banquet_guests:
  directives:
  - add_directives:
      file: package://grop_drake/banquet_hall.dmd.yaml
  environment:
    people_probability: 0.7
    edge_gap_range: [0.30, 0.55]
    posture_weights:
      upright: 0.2
      leaning: 0.25
      reaching_left: 0.125
      reaching_right: 0.125
      turned: 0.15
      standing: 0.15
  floor_clutter:
    bag_probability: 0.5
    carts: [0, 2]
