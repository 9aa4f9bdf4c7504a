# Modbus RTU register map of the Double Giken D-Hand 5ST, loaded by drivers/hand/register_map.py.
#
# ASSUMPTION TO VERIFY ON THE REAL HAND: the D-Hand 5ST protocol is not public. This map is an
# IAI-style multi-axis controller map (one RS-485 station for the hand's seven axes, 32-bit
# positions in two holding registers per axis at consecutive addresses so one write (FC16) sets
# all seven targets, a status word after each axis' position so one read (FC03) returns the whole state, coils for servo on and alarm reset), chosen because
# comparable Modbus-driven hands and multi-axis actuator controllers use that layout. A hand wired
# as one station per actuator is described by giving each actuator its own slave_id. Every address, bit and range below must be
# checked against the vendor's documentation or a bus capture before the driver moves a real hand.
#
# Units: positions are pulses (the eq. 3 actuation units); device counts on the wire are
# `sign * pulses`, two's complement, high word first when `words: 2`. Addresses are 0-based
# Modbus protocol addresses (holding registers for positions and status, coils for commands).

port:
  baudrate: 115200
  bytesize: 8
  parity: N
  stopbits: 1
  timeout_s: 0.05      # per transaction, s
  retries: 2           # extra attempts after a timeout

status_bits:           # bit numbers in each actuator's status register
  in_position: 3
  moving: 5
  alarm: 10
  servo_on: 12

coils:                 # per station
  servo_on: 0x0403
  alarm_reset: 0x0407

actuators:             # all seven, eq. 3 order
  thumb_flex:
    slave_id: 1
    target_register: 0x9900
    current_register: 0x9000
    status_register: 0x9002
    words: 2
    pulse_range: [0, 3000]
    home: 0
    sign: 1
  index_flex:
    slave_id: 1
    target_register: 0x9902
    current_register: 0x9003
    status_register: 0x9005
    words: 2
    pulse_range: [0, 3000]
    home: 0
    sign: 1
  middle_flex:
    slave_id: 1
    target_register: 0x9904
    current_register: 0x9006
    status_register: 0x9008
    words: 2
    pulse_range: [0, 3000]
    home: 0
    sign: 1
  ring_flex:
    slave_id: 1
    target_register: 0x9906
    current_register: 0x9009
    status_register: 0x900B
    words: 2
    pulse_range: [0, 3000]
    home: 0
    sign: 1
  pinky_flex:
    slave_id: 1
    target_register: 0x9908
    current_register: 0x900C
    status_register: 0x900E
    words: 2
    pulse_range: [0, 3000]
    home: 0
    sign: 1
  thumb_yaw:
    slave_id: 1
    target_register: 0x990A
    current_register: 0x900F
    status_register: 0x9011
    words: 2
    pulse_range: [0, 1500]
    home: 0
    sign: 1
  thumb_roll:
    slave_id: 1
    target_register: 0x990C
    current_register: 0x9012
    status_register: 0x9014
    words: 2
    pulse_range: [0, 1500]
    home: 0
    sign: 1
