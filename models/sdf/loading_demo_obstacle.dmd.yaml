# The obstacle of trial T1 of the loading demo (the green box of the paper's Fig. 5), near the
# south loading side of the object table; trial T2 is the same scene without it.
directives:
- add_model:
    name: obstacle
    file: package://grop_drake/obstacle_box.sdf
- add_weld:
    parent: world
    child: obstacle::box_link
    X_PC:
      translation: [0.15, -1.05, 0.0]
