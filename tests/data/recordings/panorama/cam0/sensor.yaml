# General sensor definitions.
sensor_type: camera
comment: a pan along a wall of three photographs cam0

# Sensor extrinsics wrt. the body-frame.
T_BS:
  cols: 4
  rows: 4
  data: [1.0, 0.0, 0.0, 0.0,
         0.0, 1.0, 0.0, 0.0,
         0.0, 0.0, 1.0, 0.0,
         0.0, 0.0, 0.0, 1.0]

# Camera specific definitions.
rate_hz: 15.0
resolution: [320, 240]
camera_model: pinhole
intrinsics: [0.0, 0.0, 0.0, 0.0] #fu, fv, cu, cv
distortion_model: radial-tangential
distortion_coefficients: [0.0, 0.0, 0.0, 0.0]
