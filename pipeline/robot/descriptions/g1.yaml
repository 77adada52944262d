# Unitree G1 (33.3 kg), from example-robot-data. Its legs are outside the closed form (hip pitch-roll-yaw with
# offsets between the hip joints, tilted hip roll and knee frames, ankle axes 17.6 mm apart): the numeric leg IK
# walks them. Fields: pipeline/robot/description.py; what was measured: docs/robots.md.
schema: blink.robot
version: 1
name: g1
source:
  example_robot_data: g1
legs:                      # hip pitch, hip roll, hip yaw, knee, ankle pitch, ankle roll
  left: [left_hip_pitch_joint, left_hip_roll_joint, left_hip_yaw_joint, left_knee_joint, left_ankle_pitch_joint,
         left_ankle_roll_joint]
  right: [right_hip_pitch_joint, right_hip_roll_joint, right_hip_yaw_joint, right_knee_joint,
          right_ankle_pitch_joint, right_ankle_roll_joint]
soles:                     # no sole frame: 35 mm below the ankle roll link, the bottom of its four contact spheres
  left: {frame: left_ankle_roll_link, offset: [0.0, 0.0, -0.035]}
  right: {frame: right_ankle_roll_link, offset: [0.0, 0.0, -0.035]}
reference_posture:         # example-robot-data's q0: straight legs, base at z = 0
  kind: solved
  knee: 0.9                # rad
sole_patch:                # the centres of the four contact spheres (x -0.05 and 0.12, y +-0.025 heel, +-0.03 toe)
  x: [-0.05, 0.12]
  y: [-0.025, 0.025]
collision:                 # thigh, shank and a foot box of each leg
  boxes:                   # the feet have no collision mesh: a box over the contact spheres, up to the ankle roll axis
    left_foot_box: {frame: left_ankle_roll_link, size: [0.18, 0.064, 0.035], center: [0.035, 0.0, -0.0175]}
    right_foot_box: {frame: right_ankle_roll_link, size: [0.18, 0.064, 0.035], center: [0.035, 0.0, -0.0175]}
  left_leg: [left_hip_yaw_link_0, left_knee_link_0, left_foot_box]
  right_leg: [right_hip_yaw_link_0, right_knee_link_0, right_foot_box]
  waist: pelvis_contour_link_0
  waist_against: [left_knee_link_0, left_foot_box, right_knee_link_0, right_foot_box]
