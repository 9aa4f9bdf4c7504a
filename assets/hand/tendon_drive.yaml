# Actuation of the simulated D-Hand 5ST-like hand (loaded by sim/tendon_drive.py).
#
# One drive per finger pulls one flexor tendon; the tendon runs over the finger's three flexion
# joints with a moment arm at each, so a tension T puts `moment_arm_m * T` on every flexion joint
# (equal moment arms: the coupling of sim/finger_coupling.py); torsion return springs open the
# finger when the tendon slackens. The thumb's yaw and roll are position drives.
#
# Double Giken publishes no tendon, spring or drive figure for the D-Hand 5ST: EVERY figure below
# is an ASSUMPTION, chosen next to published figures of comparable hands and stated with them.
# Recalibrate on the hardware (a fingertip force gauge and a timed free closing give the rated
# pull and the speed constant; a stalled-finger current reading gives the rated current).
units: SI (N, m, rad, s, kg m^2)

flexion:
  rated_tendon_pull_n: 80.0
  # assumption: 80 N at 8 mm gives 0.64 N m per joint, about 30 N at an index fingertip 2 cm
  # from its last joint; comparable figures: an adult's index-finger tip force is 40-50 N, a
  # high-speed three-finger hand is cited at 28 N fingertip output (IEEE Xplore 5246668, intro).
  moment_arm_m: 0.008
  # assumption: 8 mm at each of the three joints, a tendon sheath of a 16 mm wide phalanx.
  return_spring_nm_per_rad: [0.030, 0.025, 0.020]
  # assumption: proximal, middle, distal torsion springs; fully flexed they take 5-6 % of the
  # rated joint torque (a spring return must be weak against the grip it opens from).
  return_spring_preload_nm: 0.010
  # assumption: holds an unloaded finger open against its own weight (a phalanx weighs <= 0.2 N).
  reflected_inertia_kg_m2: 0.005
  # assumption: a rotor of about 1e-6 kg m^2 behind a 70:1 reduction (1e-6 * 70^2 = 4.9e-3),
  # reflected to each driven joint (a diagonal approximation of the tendon coupling); the figure
  # the issue's independent re-simulation uses.
  no_load_tendon_speed_m_s: 0.04
  # assumption: the torque-speed line T = rated * (1 - v / 0.04 m/s) for a closing tendon (full
  # pull stalled or opening): a free finger takes up its 38 mm of tendon (270 degrees of summed
  # flexion at 8 mm) in about 1.5 s, the closing time hands of this class are quoted at (0.5-1.5 s).
  viscous_damping_nm_s_per_rad: 0.01
  # assumption: friction of the tendon in its sheath, as joint damping.
  servo_stiffness_n_per_m: 40000.0
  # assumption: the drive's tendon-position loop reaches full pull 2 mm behind its commanded
  # stroke (80 N / 2 mm); a commanded stroke past contact therefore pulls at the rated figure.

thumb_placement:
  # thumb_yaw and thumb_roll: position drives (a stiff PD loop under a torque limit).
  rated_torque_nm: 1.0
  # assumption: the placement drives hold the thumb against the grip's reaction.
  stiffness_nm_per_rad: 20.0
  # assumption: 0.05 rad off its command the drive pushes with its rated torque.
  damping_nm_s_per_rad: 0.6
  # critical damping of 20 N m/rad on 5e-3 kg m^2 (2 * sqrt(20 * 5e-3) = 0.63).
  reflected_inertia_kg_m2: 0.005
  # assumption: the same drive class as the flexion drives.
