%YAML:1.0
---
# Two 640x480 cameras 3 m from the origin, world in mm, OpenCV pixels (first pixel centre
# at 0, 0). "front" stands at (3000, 0, 1000) looking along -X, "side" at (0, 3000, 1000)
# looking along -Y. The point (0, 300, 1750) mm is at OpenCV pixel (399.5, 39.5) in
# front without distortion; (-300, 0, 1750) mm is at (399.5, 39.5) in side.
calibration_time: "written by hand for voxarm's tests"
front:
   image_width: 640
   image_height: 480
   camera_matrix: !!opencv-matrix
      rows: 3
      cols: 3
      dt: d
      data: [ 8.0000000000000000e+02, 0., 3.1950000000000000e+02, 0.,
          8.0000000000000000e+02, 2.3950000000000000e+02, 0., 0., 1. ]
   dist_coeffs: !!opencv-matrix
      rows: 1
      cols: 5
      dt: d
      data: [ -1.0000000000000001e-01, 0., 0., 0., 0. ]
   R: !!opencv-matrix
      rows: 3
      cols: 3
      dt: d
      data: [ 0., 1., 0., 0., 0., -1., -1., 0., 0. ]
   t: !!opencv-matrix
      rows: 3
      cols: 1
      dt: d
      data: [ 0., 1000., 3000. ]
side:
   image_width: 640
   image_height: 480
   camera_matrix: !!opencv-matrix
      rows: 3
      cols: 3
      dt: d
      data: [ 800., 0., 319.5, 0., 800., 239.5, 0., 0., 1. ]
   rvec: !!opencv-matrix   # a half turn: (0, 1, -1) / sqrt(2) times pi
      rows: 3
      cols: 1
      dt: d
      data: [ 0., 2.221441469079183, -2.221441469079183 ]
   t: !!opencv-matrix
      rows: 3
      cols: 1
      dt: d
      data: [ 0., 1000., 3000. ]
