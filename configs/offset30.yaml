# Obstacles up to 0.3 m off the lane centre (the first obstacle runs).
sim:
  obstacle_offset_m: 0.3
