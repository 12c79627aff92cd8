# A 1 km x 1 km city of cuboid obstacles in the spirit of the seed paper's Fig. 3
# (world ENU, metres). Dense towers around the start (500, 500, 550), six of them
# above 550 m; 30 m streets; an open park between the city and the south boundary
# (y = 0 .. 202) where the best landing spot with a = 50000, b = 1 is (500, 101, 0).
name: paper_city
frame_id: map
bounds: {min: [0, 0, 0], max: [1000, 1000, 600]}
obstacles:
  - {name: south_block_1, min: [60, 202, 0], max: [160, 290, 70]}
  - {name: south_block_2, min: [190, 202, 0], max: [350, 290, 120]}
  - {name: south_block_3, min: [380, 202, 0], max: [620, 290, 180]}
  - {name: south_block_4, min: [650, 202, 0], max: [810, 290, 140]}
  - {name: south_block_5, min: [840, 202, 0], max: [940, 290, 60]}
  - {name: block_r1c1_w, min: [60, 320, 0], max: [105, 410, 234]}
  - {name: block_r1c1_e, min: [115, 320, 0], max: [160, 410, 174]}
  - {name: block_r1c2, min: [190, 320, 0], max: [290, 410, 260]}
  - {name: tower_r1c3, min: [320, 320, 0], max: [420, 410, 555]}
  - {name: tower_r1c4, min: [450, 320, 0], max: [550, 410, 565]}
  - {name: block_r1c5_w, min: [580, 320, 0], max: [625, 410, 375]}
  - {name: block_r1c5_e, min: [635, 320, 0], max: [680, 410, 315]}
  - {name: block_r1c6, min: [710, 320, 0], max: [810, 410, 335]}
  - {name: block_r1c7_a, min: [840, 320, 0], max: [885, 360, 159]}
  - {name: block_r1c7_b, min: [895, 320, 0], max: [940, 360, 109]}
  - {name: block_r1c7_c, min: [840, 370, 0], max: [885, 410, 69]}
  - {name: block_r1c7_d, min: [895, 370, 0], max: [940, 410, 139]}
  - {name: block_r2c1_s, min: [60, 440, 0], max: [160, 495, 163]}
  - {name: block_r2c1_n, min: [60, 505, 0], max: [160, 560, 203]}
  - {name: block_r2c2_w, min: [190, 440, 0], max: [235, 560, 364]}
  - {name: block_r2c2_e, min: [245, 440, 0], max: [290, 560, 304]}
  - {name: tower_r2c3, min: [320, 440, 0], max: [420, 560, 590]}
  - {name: centre_tower_w, min: [450, 440, 0], max: [490, 560, 480]}
  - {name: centre_tower_e, min: [510, 440, 0], max: [550, 560, 510]}
  - {name: tower_r2c5, min: [580, 440, 0], max: [680, 560, 575]}
  - {name: block_r2c6_w, min: [710, 440, 0], max: [755, 560, 314]}
  - {name: block_r2c6_e, min: [765, 440, 0], max: [810, 560, 254]}
  - {name: block_r2c7, min: [840, 440, 0], max: [940, 560, 253]}
  - {name: block_r3c1_a, min: [60, 590, 0], max: [105, 630, 259]}
  - {name: block_r3c1_b, min: [115, 590, 0], max: [160, 630, 209]}
  - {name: block_r3c1_c, min: [60, 640, 0], max: [105, 680, 169]}
  - {name: block_r3c1_d, min: [115, 640, 0], max: [160, 680, 239]}
  - {name: block_r3c3_w, min: [320, 590, 0], max: [365, 680, 425]}
  - {name: block_r3c3_e, min: [375, 590, 0], max: [420, 680, 365]}
  - {name: tower_r3c4, min: [450, 590, 0], max: [550, 680, 585]}
  - {name: tower_r3c5, min: [580, 590, 0], max: [680, 680, 560]}
  - {name: block_r3c6_s, min: [710, 590, 0], max: [810, 630, 320]}
  - {name: block_r3c6_n, min: [710, 640, 0], max: [810, 680, 360]}
  - {name: block_r3c7_w, min: [840, 590, 0], max: [885, 680, 184]}
  - {name: block_r3c7_e, min: [895, 590, 0], max: [940, 680, 124]}
  - {name: block_r4c1, min: [60, 710, 0], max: [160, 800, 163]}
  - {name: block_r4c2_a, min: [190, 710, 0], max: [235, 750, 300]}
  - {name: block_r4c2_b, min: [245, 710, 0], max: [290, 750, 250]}
  - {name: block_r4c2_c, min: [190, 760, 0], max: [235, 800, 210]}
  - {name: block_r4c2_d, min: [245, 760, 0], max: [290, 800, 280]}
  - {name: block_r4c3_s, min: [320, 710, 0], max: [420, 750, 251]}
  - {name: block_r4c3_n, min: [320, 760, 0], max: [420, 800, 291]}
  - {name: block_r4c4_w, min: [450, 710, 0], max: [495, 800, 368]}
  - {name: block_r4c4_e, min: [505, 710, 0], max: [550, 800, 308]}
  - {name: block_r4c5, min: [580, 710, 0], max: [680, 800, 266]}
  - {name: block_r4c7_s, min: [840, 710, 0], max: [940, 750, 173]}
  - {name: block_r4c7_n, min: [840, 760, 0], max: [940, 800, 213]}
  - {name: block_r5c1_w, min: [60, 830, 0], max: [105, 940, 44]}
  - {name: block_r5c1_e, min: [115, 830, 0], max: [160, 940, 20]}
  - {name: block_r5c2, min: [190, 830, 0], max: [290, 940, 165]}
  - {name: block_r5c3_a, min: [320, 830, 0], max: [365, 880, 264]}
  - {name: block_r5c3_b, min: [375, 830, 0], max: [420, 880, 214]}
  - {name: block_r5c3_c, min: [320, 890, 0], max: [365, 940, 174]}
  - {name: block_r5c3_d, min: [375, 890, 0], max: [420, 940, 244]}
  - {name: block_r5c4_s, min: [450, 830, 0], max: [550, 880, 167]}
  - {name: block_r5c4_n, min: [450, 890, 0], max: [550, 940, 207]}
  - {name: block_r5c5_w, min: [580, 830, 0], max: [625, 940, 239]}
  - {name: block_r5c5_e, min: [635, 830, 0], max: [680, 940, 179]}
  - {name: block_r5c6, min: [710, 830, 0], max: [810, 940, 115]}
  - {name: block_r5c7_a, min: [840, 830, 0], max: [885, 880, 94]}
  - {name: block_r5c7_b, min: [895, 830, 0], max: [940, 880, 44]}
  - {name: block_r5c7_c, min: [840, 890, 0], max: [885, 940, 20]}
  - {name: block_r5c7_d, min: [895, 890, 0], max: [940, 940, 74]}
  - {name: lake, min: [80, 50, 0], max: [220, 130, 2]}
  - {name: trees, min: [800, 60, 0], max: [900, 140, 15]}
