# The static world of the GROP banquet study: floor, banquet table (long axis along world x,
# centred at the origin) and the loading table south-west of it. Chairs, people and the robot
# are added per environment by grop_drake.world.scene / grop_drake.station.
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
- add_model:
    name: loading_table
    file: package://grop_drake/loading_table.sdf
- add_weld:
    parent: world
    child: loading_table::table_link
    X_PC:
      translation: [-1.2, -3.05, 0.0]
