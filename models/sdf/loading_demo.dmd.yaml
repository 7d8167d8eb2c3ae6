# Sim version of the paper's Fig. 5 real-robot scene (experiments/loading_demo.py): the
# object table (loading_table.sdf, 1.2 m x 0.6 m, top 0.75 m) centred at the origin, and two
# walls of counters (loading_table.sdf) that make the east loading side a long detour from
# the robot's start in the south-west: one runs south from just beside the table's east end
# (x = 0.9), one runs west along y = 0.9 north of the table, so the east side is reached
# around the west end of the north wall. The T1 obstacle is in loading_demo_obstacle.dmd.yaml.
directives:
- add_model:
    name: floor
    file: package://grop_drake/floor.sdf
- add_weld:
    parent: world
    child: floor::floor_link
- add_model:
    name: object_table
    file: package://grop_drake/loading_table.sdf
- add_weld:
    parent: world
    child: object_table::table_link
- add_model:
    name: east_wall_0
    file: package://grop_drake/loading_table.sdf
- add_weld:
    parent: world
    child: east_wall_0::table_link
    X_PC:
      translation: [0.95, -1.15, 0.0]
      rotation: !Rpy { deg: [0.0, 0.0, 90.0] }
- add_model:
    name: east_wall_1
    file: package://grop_drake/loading_table.sdf
- add_weld:
    parent: world
    child: east_wall_1::table_link
    X_PC:
      translation: [0.95, -2.35, 0.0]
      rotation: !Rpy { deg: [0.0, 0.0, 90.0] }
- add_model:
    name: east_wall_2
    file: package://grop_drake/loading_table.sdf
- add_weld:
    parent: world
    child: east_wall_2::table_link
    X_PC:
      translation: [0.95, -3.55, 0.0]
      rotation: !Rpy { deg: [0.0, 0.0, 90.0] }
- add_model:
    name: north_wall_0
    file: package://grop_drake/loading_table.sdf
- add_weld:
    parent: world
    child: north_wall_0::table_link
    X_PC:
      translation: [0.3, 0.95, 0.0]
- add_model:
    name: north_wall_1
    file: package://grop_drake/loading_table.sdf
- add_weld:
    parent: world
    child: north_wall_1::table_link
    X_PC:
      translation: [-0.9, 0.95, 0.0]
- add_model:
    name: north_wall_2
    file: package://grop_drake/loading_table.sdf
- add_weld:
    parent: world
    child: north_wall_2::table_link
    X_PC:
      translation: [-2.1, 0.95, 0.0]
