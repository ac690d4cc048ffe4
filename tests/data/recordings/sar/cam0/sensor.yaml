# General sensor definitions.
sensor_type: camera
comment: graf1.png on a desk a hand sweeping over it cam0

# Sensor extrinsics wrt. the body-frame.
T_BS:
  cols: 4
  rows: 4
  data: [1.0, 0.0, 0.0, 0.0,
         0.0, 1.0, 0.0, 0.0,
         0.0, 0.0, 1.0, 0.0,
         0.0, 0.0, 0.0, 1.0]

# Camera specific definitions.
rate_hz: 30.0
resolution: [640, 480]
camera_model: pinhole
intrinsics: [600.0, 600.0, 320.0, 240.0] #fu, fv, cu, cv
distortion_model: radial-tangential
distortion_coefficients: [0.0, 0.0, 0.0, 0.0]
