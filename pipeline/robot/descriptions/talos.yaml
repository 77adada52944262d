# Talos (PAL Robotics, 90.3 kg), the robot of blink's released models. Fields: pipeline/robot/description.py.
schema: blink.robot
version: 1
name: talos
source:
  example_robot_data: talos
legs:                      # hip yaw, hip roll, hip pitch, knee, ankle pitch, ankle roll
  left: [leg_left_1_joint, leg_left_2_joint, leg_left_3_joint, leg_left_4_joint, leg_left_5_joint, leg_left_6_joint]
  right: [leg_right_1_joint, leg_right_2_joint, leg_right_3_joint, leg_right_4_joint, leg_right_5_joint,
          leg_right_6_joint]
soles:
  left: left_sole_link
  right: right_sole_link
reference_posture:
  kind: model              # example-robot-data's q0: the SRDF half_sitting posture (knees 0.86 rad)
sole_patch:                # m in the sole frame: the mesh vertices of leg_*_6_link at the sole plane
  x: [-0.108, 0.097]
  y: [-0.062, 0.062]
collision:                 # thigh, shank, ankle, foot of each leg; the hip links touch the waist by construction
  left_leg: [leg_left_3_link_0, leg_left_4_link_0, leg_left_5_link_0, leg_left_6_link_0]
  right_leg: [leg_right_3_link_0, leg_right_4_link_0, leg_right_5_link_0, leg_right_6_link_0]
  waist: base_link_0
  waist_against: [leg_left_4_link_0, leg_left_5_link_0, leg_left_6_link_0, leg_right_4_link_0, leg_right_5_link_0,
                  leg_right_6_link_0]
step_box:                  # m: x_s, y_s, x_e, y_e (Talos reaches x_e in about [-0.3, 0.3], y_e in [0.13, 0.41])
  lower: [-0.45, -0.05, -0.45, -0.05]
  upper: [0.45, 0.55, 0.45, 0.55]
