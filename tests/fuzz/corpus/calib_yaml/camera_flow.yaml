image_width: 640
image_height: 480
camera_matrix: {rows: 3, cols: 3, data: [384.2, 0, 319.5, 0, 384.2, 236.4, 0, 0, 1]}
distortion_model: plumb_bob
distortion_coefficients: {rows: 1, cols: 5, data: [-0.05, 0.01, 0.001, -0.001, 0.0]}
