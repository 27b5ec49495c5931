# Planner tuning probe: twice the paper's maximum angular velocity.
control:
  max_angular_rad_s: 2.0
