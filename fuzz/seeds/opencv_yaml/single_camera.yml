%YAML:1.0
---
calibration_time: "Mon 1 Jan"
image_width: 640
image_height: 480
flags: 0
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 800., 0., 319.5, 0., 800., 239.5, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 5
   cols: 1
   dt: d
   data: [ -0.2, 0.05, 0., 0., 0. ]
avg_reprojection_error: 0.31
rvec: [ 0.1, 0.2, 0.3 ]
tvec: [ 1., 2., 3. ]
