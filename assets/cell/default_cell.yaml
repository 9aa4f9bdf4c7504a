# The robot cell: where the arm stands relative to the appliance, and the console's vis world.
# Frames: docs/conventions.md. Appliance frame = the sim world of a generation run; the arm base
# frame is base_link of assets/arm/sda5f.urdf (z up, +x forward). Paths are relative to this file.
schema: atconsole.cell
version: 1
name: default
appliance: ../appliances/microwave/microwave.yaml
arm_urdf: ../arm/sda5f.urdf
hand_urdf: ../hand/dhand5st.urdf
# Arm base on the table 0.55 m in front of the appliance origin (0.36 m from the casing front),
# centred on the bay (x = 0.14 m), facing it: base +x = appliance +y (rotation of +90 deg about z).
appliance_T_base:
  position: [0.14, -0.55, 0.0]
  wxyz: [0.70710678118654752, 0.0, 0.0, 0.70710678118654752]
# The vis world is the arm base frame.
vis_T_base:
  position: [0.0, 0.0, 0.0]
  wxyz: [1.0, 0.0, 0.0, 0.0]
# Arm joints (rad, S L E U R B T) shown before the first state arrives: hand just in front of
# the casing at bay height.
home_arm_positions: [0.0, -0.2, 0.0, 1.9, 0.0, 0.9, 0.0]
