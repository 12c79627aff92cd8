# Two touching buildings whose footprints cover the whole ground (test map): no landable cell.
name: no_landing
frame_id: map
bounds: {min: [0, 0, 0], max: [50, 50, 40]}
obstacles:
  - {name: west_block, min: [0, 0, 0], max: [25, 50, 20]}
  - {name: east_block, min: [25, 0, 0], max: [50, 50, 30]}
