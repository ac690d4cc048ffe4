# General sensor definitions.
sensor_type: camera
comment: synthetic AGV approach to a box cam1

# Sensor extrinsics wrt. the body-frame.
T_BS:
  cols: 4
  rows: 4
  data: [0.0, -0.198669330795, 0.980066577841, 0.0,
         -1.0, 0.0, 0.0, -0.1,
         0.0, -0.980066577841, -0.198669330795, 0.5,
         0.0, 0.0, 0.0, 1.0]

# Camera specific definitions.
rate_hz: 16.0
resolution: [320, 240]
camera_model: pinhole
intrinsics: [260.0, 260.0, 159.5, 119.5] #fu, fv, cu, cv
distortion_model: radial-tangential
distortion_coefficients: [0.0, 0.0, 0.0, 0.0]
