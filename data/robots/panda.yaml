# Franka Emika Panda + Franka Hand + eye-in-hand Intel RealSense D435: the robot description that
# nbvgrasp::robot::PandaModel, the physics backends and the calibration tools load.
#
# Sources (see also /work/shared/reference/panda_and_camera.md, which gathered them):
#   - kinematics and limits: Franka Emika "Robot and interface specifications" (frankaemika.github.io/docs,
#     control_parameters), modified (Craig) DH convention: T_{i-1,i} = Rx(alpha) Tx(a) Rz(theta_i) Tz(d)
#   - inertials: Gaz, Cognetti, Oliva, Robuffo Giordano, De Luca, "Dynamic identification of the Franka
#     Emika Panda robot with retrieval of feasible parameters using penalty-based optimization", RA-L 2019
#     (values about the link COM, expressed in the link frame); hand and fingers from franka_ros
#     franka_description
#   - hand, TCP and fingers: franka_ros franka_description (hand.xacro), VGN/active_grasp conventions
# Units: SI (m, rad, kg, kg m^2, rad/s, N m).

name: panda

# Rows: joints 1..7 then the flange (link8), which has no joint. theta_i = q_i is added to each joint row.
dh:
  #        a        d      alpha
  - [ 0.0,     0.333,  0.0        ]  # joint 1
  - [ 0.0,     0.0,   -1.5707963267948966 ]  # joint 2
  - [ 0.0,     0.316,  1.5707963267948966 ]  # joint 3
  - [ 0.0825,  0.0,    1.5707963267948966 ]  # joint 4
  - [-0.0825,  0.384, -1.5707963267948966 ]  # joint 5
  - [ 0.0,     0.0,    1.5707963267948966 ]  # joint 6
  - [ 0.088,   0.0,    1.5707963267948966 ]  # joint 7
  - [ 0.0,     0.107,  0.0        ]  # flange (fixed)

joint_limits:
  lower:    [-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973]
  upper:    [ 2.8973,  1.7628,  2.8973, -0.0698,  2.8973,  3.7525,  2.8973]
  velocity: [ 2.175,   2.175,   2.175,   2.175,   2.61,    2.61,    2.61  ]
  torque:   [ 87.0,    87.0,    87.0,    87.0,    12.0,    12.0,    12.0  ]

cartesian_limits:
  linear_velocity: 1.7    # m/s
  angular_velocity: 2.5   # rad/s

configurations:
  ready:        [0.0, -0.79, 0.0, -2.356, 0.0, 1.57, 0.79]
  active_grasp: [0.0, -1.39, 0.0, -2.36,  0.0, 1.57, 0.79]

# Mass (kg), COM (m, link frame) and inertia about the COM (kg m^2: xx yy zz xy xz yz).
inertials:
  link1: {mass: 4.970684, com: [ 0.003875,  0.002081, -0.04762 ],  inertia: [0.70337,  0.70661,  0.009117, -1.39e-4,  0.006772,  0.019169]}
  link2: {mass: 0.646926, com: [-0.003141, -0.02872,   0.003495],  inertia: [0.007962, 0.02811,  0.025995, -3.925e-3, 0.010254,  7.04e-4 ]}
  link3: {mass: 3.228604, com: [ 0.027518,  0.039252, -0.066502],  inertia: [0.037242, 0.036155, 0.01083,  -4.761e-3, -0.011396, -0.012805]}
  link4: {mass: 3.587895, com: [-0.05317,   0.104419,  0.027454],  inertia: [0.025853, 0.019552, 0.028323,  7.796e-3, -1.332e-3,  8.641e-3]}
  link5: {mass: 1.225946, com: [-0.011953,  0.041065, -0.038437],  inertia: [0.035549, 0.029474, 0.008627, -2.117e-3, -4.037e-3,  2.29e-4 ]}
  link6: {mass: 1.666555, com: [ 0.060149, -0.014117, -0.010517],  inertia: [0.001964, 0.004354, 0.005433,  1.09e-4,  -1.158e-3,  3.41e-4 ]}
  link7: {mass: 0.735522, com: [ 0.010517, -0.004252,  0.061597],  inertia: [0.012516, 0.010027, 0.004815, -4.28e-4,  -1.196e-3, -7.41e-4 ]}
  hand:  {mass: 0.73,     com: [-0.01,      0.0,       0.03    ],  inertia: [0.001,    0.0025,   0.0017,    0.0,       0.0,       0.0     ]}
  finger: {mass: 0.015,   com: [ 0.0,       0.0,       0.0     ],  inertia: [2.375e-6, 2.375e-6, 7.5e-7,    0.0,       0.0,       0.0     ]}

# Self-collision capsules of the real robot's controller (radius, length), per link.
capsules:
  link1: [[0.06, 0.283]]
  link2: [[0.06, 0.12]]
  link3: [[0.06, 0.15]]
  link4: [[0.06, 0.12]]
  link5: [[0.06, 0.10], [0.025, 0.14]]
  link6: [[0.05, 0.08]]
  link7: [[0.04, 0.14]]
  hand:  [[0.04, 0.1], [0.02, 0.1]]

hand:
  # Hand frame on the flange: rpy (0, 0, -pi/4), no translation.
  flange_to_hand_rpy: [0.0, 0.0, -0.7853981633974483]
  tcp_offset: 0.1034            # TCP = hand * Tz(tcp_offset), between the finger pads
  finger_origin_z: 0.0584       # finger joints: prismatic along +-y of the hand, at this z
  finger_travel: 0.04           # per finger; maximum opening 0.08
  finger_velocity: 0.2          # m/s per finger
  pad_size: [0.0175, 0.0152, 0.0185]   # rubber pad box per finger (x y z)
  pad_center_z: 0.04525         # in the finger frame: pad spans z = 0.0944..0.1129 in the hand frame
  palm_size: [0.06, 0.2, 0.066] # palm block (hand x y z) between the flange and z = 0.066
  max_width: 0.08               # grasp conventions (VGN): maximum opening
  finger_depth: 0.05            # grasp conventions (VGN): finger depth along the approach

# Eye-in-hand D435 mount (depth optical frame, OpenCV: x right, y down, z forward) in the hand frame.
# Design choice for the simulation (not a measured extrinsic; calibrate a real robot with
# `nbvgrasp calibrate`): the optical axis is parallel to the approach axis (+z of the hand); the camera
# sits on a bracket on the hand's +x side face, 5 cm off the centre line (clearing the 6 cm-thick palm),
# and 6 cm along the approach from the hand frame, i.e. about 5 cm behind the finger tips (z = 0.113).
# The image x axis runs along the finger closing direction (hand +y) and the image "down" toward the
# fingers (hand -x): the nearest finger edge is then >= 38 deg off-axis in the image's vertical direction,
# outside the D435's 32 deg half field of view, so the fingers stay out of the picture.
camera:
  hand_to_camera_xyz: [0.05, 0.0, 0.06]
  hand_to_camera_rpy: [0.0, 0.0, 1.5707963267948966]   # camera x = hand y, camera y = -hand x, z = z
