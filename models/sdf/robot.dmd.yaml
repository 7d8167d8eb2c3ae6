# Mobile manipulator: Segway RMP 110 base + UR5e arm + lumped Robotiq 2F-140.
# The base is NOT welded to the world: grop_drake.world.robot.AddMobileManipulator adds a planar
# joint (x, y, theta) between the world and rmp110::base_link.
directives:
- add_model:
    name: rmp110
    file: package://grop_drake/rmp110.sdf
- add_model:
    name: ur5e
    file: package://grop_drake/ur5e.sdf
- add_weld:
    parent: rmp110::arm_mount
    child: ur5e::ur_base_link
- add_model:
    name: robotiq_2f140
    file: package://grop_drake/robotiq_2f140.sdf
- add_weld:
    parent: ur5e::wrist_3_link
    child: robotiq_2f140::gripper_body
