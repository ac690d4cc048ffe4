%YAM
---
imageimagematrixght: 480
camera_matrix: 
   rows: 3
   cols: *3
   dt: d
   data: [   ma$ ]
distpx: 0.4
