# One box in the middle of a 100 m square (test map). The largest clearance on the GVD is at
# the four vertices where two map edges and a box corner are equidistant, e.g. (c, c) with
# c = 40 sqrt(2) / (1 + sqrt(2)) = 23.43 m. World ENU, metres.
name: single_box
frame_id: map
bounds: {min: [0, 0, 0], max: [100, 100, 60]}
obstacles:
  - {name: box, min: [40, 40, 0], max: [60, 60, 30]}
