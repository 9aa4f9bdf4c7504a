# The robot cell (docs/conventions.md): the cell world is on the floor, z up, and is the
# console's vis world. ATCONSOLE_CELL names another file of this form. Paths are relative to
# this file; poses are {position (m), wxyz (unit quaternion)} in the cell world.
schema: atconsole.cell
version: 2
name: default
appliance: ../appliances/microwave/microwave.yaml
arm_urdf: ../arm/sda5f.urdf
hand_urdf: ../hand/dhand5st.urdf
# The SDA5F's base_link at the world origin, facing +x.
world_T_robot_base:
  position: [0.0, 0.0, 0.0]
  wxyz: [1.0, 0.0, 0.0, 0.0]
# The torso axis held here (rad); the right arm hangs from the torso's -y side.
torso_angle: 0.0
# The microwave on a table 0.50 m high, its front (appliance -y) facing the robot (appliance
# +y = world +x, a -90 deg turn about z), the electronics bay (appliance x = 0.14 m) at world
# y = -0.34 m, on the right arm's side. `atconsole calibrate cell` stores a registered pose
# in the database, which the console uses instead.
world_T_appliance:
  position: [0.45, -0.20, 0.50]
  wxyz: [0.70710678118654752, 0.0, 0.0, -0.70710678118654752]
# The hand's palm frame in tool0 (omit for sim.arm_urdf.tool0_T_palm: fingers out of the tool
# face, palm facing tool0 +x, behind a 10 mm adapter plate).
# Arm joints (rad, S L E U R B T) shown before the first state arrives: the palm 0.15 m above
# the casing top over the bay's front, fingers forward and down (45 deg), every joint at least
# 13 % of its range from a limit.
home_arm_positions: [1.45, -1.359, -1.231, -1.099, -0.406, -1.348, 0.041]
