# The paper's controller alone: no lane-centring term (vinenav.core.lane).
lane:
  gain_rad_s_per_m: 0.0
