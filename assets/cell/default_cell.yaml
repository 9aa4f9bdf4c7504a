# The robot cell (docs/conventions.md): the cell world is on the floor, z up, and is the
# console's vis world. ATCONSOLE_CELL names another file of this form. Paths are relative to
# this file; poses are {position (m), wxyz (unit quaternion)} in the cell world.
schema: atconsole.cell
version: 2
name: default
appliance: ../appliances/microwave/microwave.yaml
arm_urdf: ../arm/sda5f.urdf
hand_urdf: ../hand/dhand5st.urdf
# The SDA5F's base_link on the floor 0.35 m behind and 0.40 m to the right of the world
# origin, turned 60 deg left (about z): the placement `python benchmarks/cell_placement.py
# --search` found to reach every AT of A and B generated for this cell (README, "The robot
# cell").
world_T_robot_base:
  position: [-0.35, -0.40, 0.0]
  wxyz: [0.86602540378443865, 0.0, 0.0, 0.5]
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
# face, palm facing tool0 +x, behind a 10 mm adapter plate). Here the back of the palm is on
# the adapter plate: the palm faces out of the tool face (palm +z = tool0 +z), the fingers
# point along tool0 +x, the palm's 26 mm thickness and the 10 mm plate put its palmar face
# 36 mm out. With the fingers along the tool axis the arm's links T and B lie 0.26 m back
# along them, inside the housing for most grasps of A and B; behind the palm they leave the
# bay through its open side. Check the real hand's flange adapter before using this cell.
tool0_T_palm:
  position: [0.0, 0.0, 0.036]
  wxyz: [0.70710678118654752, 0.0, 0.0, -0.70710678118654752]
# Arm joints (rad, S L E U R B T) shown before the first state arrives: the palm 0.20 m above
# the casing top over the bay's front (world (0.30, -0.34, 1.00) m), facing down, fingers
# towards the front (world -x); the wrist behind the palm points straight up, out of the
# operator view. At 0.15 m the embedded demo's wrist motion brought the thumb onto the cover
# (a workspace hold); here 528 hand postures (random and the range's corners) clear the
# housing at home and the demo follows. Every joint is at least 6 % of its range from a limit.
home_arm_positions: [-0.361, 1.295, 2.203, -0.045, -0.429, -1.664, 0.456]
