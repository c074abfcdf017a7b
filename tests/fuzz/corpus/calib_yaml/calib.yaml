format: nbvgrasp-camera-calibration-1
recording: data/calibration/panda_d435_synthetic
T_flange_camera:
  position: [0.035355339059327376, -0.03535533905932738, 0.06]
  quaternion_xyzw: [0, 0, 0.3826834323650896, 0.9238795325112868]
  matrix:
    - [0.7071067811865477, -0.7071067811865474, 0, 0.035355339059327376]
    - [0.7071067811865474, 0.7071067811865477, 0, -0.03535533905932738]
    - [0, 0, 1, 0.06]
    - [0, 0, 0, 1]
  stddev_position_m: [0.0001, 0.0001, 0.0002]
  stddev_rotation_deg: [0.01, 0.01, 0.02]
T_base_board:
  position: [0.36, 0.1, 0]
  quaternion_xyzw: [1, 0, 0, 0]
intrinsics_refined: true
camera:
  image_width: 640
  image_height: 480
  camera_matrix: {rows: 3, cols: 3, data: [384.2, 0, 319.5, 0, 384.2, 236.4, 0, 0, 1]}
  distortion_model: plumb_bob
  distortion_coefficients: {rows: 1, cols: 5, data: [0, 0, 0, 0, 0]}
residuals:
  rms_px: 0.52
