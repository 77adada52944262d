# Romeo (Aldebaran / SoftBank, 40.5 kg), from example-robot-data. Fields: pipeline/robot/description.py.
schema: blink.robot
version: 1
name: romeo
source:
  example_robot_data: romeo
legs:                      # hip yaw, hip roll, hip pitch, knee, ankle pitch, ankle roll
  left: [LHipYaw, LHipRoll, LHipPitch, LKneePitch, LAnklePitch, LAnkleRoll]
  right: [RHipYaw, RHipRoll, RHipPitch, RKneePitch, RAnklePitch, RAnkleRoll]
soles:                     # 0.0684 m below the ankle centre, on the ankle roll joint
  left: l_sole
  right: r_sole
reference_posture:         # example-robot-data's q0 has straight legs (knees at their 0 rad limit): bend them
  kind: solved
  knee: 0.75               # rad: 0.86 (Talos's half-sitting) leaves Romeo's ankle pitch 0.17 rad from its limit
sole_patch:                # the footprint of the foot's collision mesh
  from_mesh: l_ankle_0
collision:                 # thigh, shank, foot of each leg (Romeo's collision model has no separate ankle link)
  left_leg: [LHipPitchLink_0, LKneePitchLink_0, l_ankle_0]
  right_leg: [RHipPitchLink_0, RKneePitchLink_0, r_ankle_0]
  waist: body_0
  waist_against: [LKneePitchLink_0, l_ankle_0, RKneePitchLink_0, r_ankle_0]
step_box:                  # m: x_s, y_s, x_e, y_e. Talos's box scaled by the leg length (x +-0.376, y -0.042..0.46) held
  lower: [-0.3, 0.0, -0.3, 0.0]   # 1.1 % feasible steps; the feasible ones of its 5 000 uniform samples span x_s
  upper: [0.3, 0.4, 0.3, 0.4]     # -0.08..0.19, y_s 0.11..0.26, x_e -0.04..0.18, y_e 0.11..0.27: this box keeps
                                  # a 0.1 m infeasible band around them
