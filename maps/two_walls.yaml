# Two long parallel walls (test map): the GVD between them is the midline y = 50 m,
# clearance 25 m. World ENU, metres.
name: two_walls
frame_id: map
bounds: {min: [0, 0, 0], max: [200, 100, 50]}
obstacles:
  - {name: south_wall, min: [20, 20, 0], max: [180, 25, 30]}
  - {name: north_wall, min: [20, 75, 0], max: [180, 80, 30]}
