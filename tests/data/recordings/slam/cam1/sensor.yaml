# General sensor definitions.
sensor_type: camera
comment: simulated office lap cam1

# Sensor extrinsics wrt. the body-frame.
T_BS:
  cols: 4
  rows: 4
  data: [0.0, 0.0, 1.0, 0.3,
         -1.0, 0.0, 0.0, -0.088,
         0.0, -1.0, 0.0, 0.5,
         0.0, 0.0, 0.0, 1.0]

# Camera specific definitions.
rate_hz: 2.0
resolution: [320, 240]
camera_model: pinhole
intrinsics: [160.0, 160.0, 159.5, 119.5] #fu, fv, cu, cv
distortion_model: radial-tangential
distortion_coefficients: [0.0, 0.0, 0.0, 0.0]
