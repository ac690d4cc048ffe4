%YAML:1.0
---
image_width: 640
image_height: 480
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 8.0037547510701427e+02, 0., 3.2129269677890125e+02, 0.,
       8.0047597030116674e+02, 2.3821334601568046e+02, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ 2.8509823011081491e-04, 3.1937193824688466e-02,
       1.9176015771603359e-04, -6.9100159467930429e-04, 0. ]
avg_reprojection_error: 7.4506699220725323e-02
projector_width: 640
projector_height: 400
projector_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 6.0002628867065880e+02, 0., 3.1763720837490746e+02, 0.,
       6.0007817994445782e+02, 2.2572670912268194e+02, 0., 0., 1. ]
projector_distortion: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ 3.6049244671322680e-03, -2.7505934590286205e-02,
       -2.6673987449209897e-05, -1.3792103744566893e-04, 0. ]
T_proj_from_cam: !!opencv-matrix
   rows: 4
   cols: 4
   dt: d
   data: [ 9.9040066619534806e-01, 3.1204561377981232e-05,
       1.3822633405428258e-01, -1.9806958671273400e-01,
       -4.6071125764474288e-05, 9.9999999349396662e-01,
       1.0435285413036495e-04, 9.4805801440752346e-06,
       -1.3822632989869238e-01, -1.0971937907027654e-04,
       9.9040066118939751e-01, 2.7671308991913852e-02, 0., 0., 0., 1. ]
projector_rms_px: 5.6678635950377920e-02
stereo_rms_px: 6.6670713808152954e-02
camera_given: 0
poses: [ pose_00, pose_01, pose_02, pose_03, pose_04, pose_05 ]
corners_per_pose: [ 54, 54, 54, 54, 54, 54 ]
