camera:  # The RGB-D camera: Intel RealSense D435i at 640x480, and its mount.
  depth:  # Pinhole intrinsics in OpenCV's convention (cx, cy from the top-left pixel corner).
    width: 640  # image width in pixels (>= 16; <= 16384)
    height: 480  # image height in pixels (>= 16; <= 16384)
    fx: 387.342498779297  # focal length x in pixels (> 0)
    fy: 387.342498779297  # focal length y in pixels (> 0)
    cx: 321.910675048828  # principal point x in pixels (within the central half)
    cy: 236.759078979492  # principal point y in pixels (within the central half)
  color:  # Pinhole intrinsics in OpenCV's convention (cx, cy from the top-left pixel corner).
    width: 640  # image width in pixels (>= 16; <= 16384)
    height: 480  # image height in pixels (>= 16; <= 16384)
    fx: 617.4224243164  # focal length x in pixels (> 0)
    fy: 617.789978027344  # focal length y in pixels (> 0)
    cx: 316.722351074219  # principal point x in pixels (within the central half)
    cy: 244.21875  # principal point y in pixels (within the central half)
  max_depth_mm: 8000  # readings beyond this count as no reading (paper: 0..8 m) (> 0; <= 65535)
  aligned: true  # depth is aligned to colour (the authors' node used aligned depth)
  mount:  # Where the camera's optical centre sits on the robot and how it is tilted.
    height_m: 0.45  # optical centre above the ground (> 0.05; <= 5.0)
    pitch_deg: 0.0  # pitch, positive looks up (>= -45.0; <= 45.0)
    roll_deg: 0.0  # roll about the optical axis, positive tilts the right side down (>= -45.0; <= 45.0)
    forward_m: 0.2  # ahead of the base footprint centre (>= -1.0; <= 1.0)
    lateral_m: 0.0  # left of the base footprint centre line (>= -0.5; <= 0.5)
  mount_estimate:  # The camera mount estimated from the ground plane (``camera.mount_estimate``).
    enabled: true  # estimate height, pitch and roll from the ground (off: the configured mount)
    every_n_frames: 5  # fit the ground on every n-th frame (speed; 5: twice a second at 10 Hz, so a changed mount is followed within a second) (>= 1; <= 1000)
    grid_px: 16  # ground points from every n-th row and column (>= 1; <= 64)
    top_row_fraction: 0.5  # ground points from this fraction of the image height down (>= 0.0; < 1.0)
    min_range_m: 0.3  # ground points from this depth ... (> 0.0)
    max_range_m: 4.0  # ... to this depth (stereo noise grows with the square of depth) (> 0.0; <= 20.0)
    inlier_m: 0.03  # points within this of a plane count for it (> 0.0; <= 0.5)
    hypotheses: 48  # RANSAC planes tried per fit (>= 1; <= 1000)
    min_points: 40  # a fit needs at least this many ground points (inliers) (>= 3)
    min_inlier_fraction: 0.3  # and this fraction of the candidate points must lie on it (>= 0.0; <= 1.0)
    max_height_error_m: 0.8  # fits more than this from the configured height are refused (a camera mounted 0.3-1.2 m up is found from the 0.45 m default) (> 0.0; <= 2.0)
    max_angle_error_deg: 10.0  # fits tilted more than this from the configured mount are refused (> 0.0; <= 45.0)
    alpha: 0.3  # exponential filter weight of the newest fit (> 0.0; <= 1.0)
    update_height_m: 0.02  # the planner changes its mount when the estimate moves more than this ... (>= 0.0)
    update_angle_deg: 0.5  # ... or more than this in pitch or roll (>= 0.0)
detector:  # Depth-window detector (paper, Algorithm 1).
  far_ratio: 0.5  # far field = depth above this fraction of the frame's maximum valid depth (> 0.0; < 1.0)
  min_area_fraction: 0.01  # windows smaller than this fraction of the frame are rejected (>= 0.0; <= 1.0)
  min_valid_fraction: 0.3  # frames with fewer valid depth pixels than this fraction give no window (>= 0.0; <= 1.0)
  min_ground_valid_fraction: 0.55  # a frame under min_valid_fraction still gives a window when this fraction of the part below the horizon reads (sky_cut on: the sky reads nothing by nature; 1 = off) (>= 0.0; <= 1.0)
  max_percentile: 99.0  # the frame's maximum depth is this percentile of its valid depths (robust to speckle) (> 0.0; <= 100.0)
  downsample: 4  # the mask is built on every n-th row and column (speed) (>= 1; <= 16)
  sky_cut: true  # ignore far field well above the horizon, where the sky joins the row end (off = paper)
  horizon_row_fraction: 0.5  # image row of the horizon as a fraction of the height (level camera: cy / height) (>= 0.0; <= 1.0)
  sky_margin_fraction: 0.1  # far field more than this fraction of the height above the horizon is ignored (>= 0.0; <= 1.0)
  min_border_ratio: 0.7  # a far region whose surroundings are nearer than this fraction of the threshold is a hole in the canopy, not the row end (0 = off = paper) (>= 0.0; <= 1.0)
  column_profile: 0.5  # window columns: those where the far region is at least this fraction of its tallest column (drops far field seen low through the trunks; 0 = off = the whole bounding box) (>= 0.0; <= 1.0)
  washout_row_fraction: 0.65  # the ground zone for the washout test: image rows below this fraction of the height (>= 0.0; < 1.0)
  washout_invalid_fraction: 1.0  # a frame whose ground zone has more than this fraction without a reading is washed out by sunlight: no window (1 = off: a sunlit patch on the ground leaves the row end readable; washout_fragments judges what survives instead) (>= 0.0; <= 1.0)
  open_above_horizon: true  # no reading between the horizon and the sky cut counts as far field: beyond range or sky, seen over the lane (off = paper: only readings count)
  drop_capped: true  # far field with two vertically adjacent readings nearer than min_border_ratio x the threshold above it in its column is seen under or through a nearer surface (trunks under the canopy, canopy holes), not the row end, which is open above (off = paper)
  washout_fragments: true  # a frame whose far field lies mostly in pieces smaller than the area threshold is washed out by sunlight (the fragments it leaves): no window (off = paper)
  core_ratio: 0.9  # the window's columns are the far region's core: depth above this fraction of the frame's maximum, or no reading (beyond range), inside the region (0 = off) (>= 0.0; <= 1.0)
  max_width_fraction: 0.9  # a far region wider than this fraction of the frame is open field, not a row end (> 0.0; <= 1.0)
control:  # Parabolic control law (paper, equations 2 and 3) and optional shaping.
  max_linear_m_s: 1.0  # linear velocity at d = 0 (>= 0.0; <= 2.0)
  max_angular_rad_s: 1.0  # angular velocity at |d| = w/2 (>= 0.0; <= 4.0)
  smoothing_alpha: 1.0  # exponential filter weight of the newest command (1 = no smoothing) (> 0.0; <= 1.0)
  max_linear_accel_m_s2: 0.0  # linear acceleration limit, 0 = none (>= 0.0; <= 100.0)
  max_angular_accel_rad_s2: 0.0  # angular acceleration limit, 0 = none (>= 0.0; <= 100.0)
lane:  # Lane centring: a steering term from the canopy walls seen in the near-field depth.
  gain_rad_s_per_m: 2.0  # angular velocity per metre of lane-centre offset ahead (0 = off = paper) (>= 0.0; <= 20.0)
  min_range_m: 1.5  # walls are looked for from this depth ... (> 0.0)
  max_range_m: 5.0  # ... to this depth (> 0.0; <= 20.0)
  min_height_m: 0.3  # wall points are at least this high above the ground (>= 0.0; <= 5.0)
  max_height_m: 1.6  # and at most this high (> 0.0; <= 5.0)
  min_wall_offset_m: 0.45  # points nearer than this to the optical axis are not walls (an obstacle in the lane, the row end): the robot must not swerve round what the obstacle stop handles (>= 0.0; <= 5.0)
  inner_percentile: 80.0  # a wall's inner edge: this percentile of its points' distance towards the lane centre (> 0.0; < 100.0)
  min_points: 8  # each wall needs this many points (on the downsampled grid) or the term is off (>= 1; <= 100000)
  bin_m: 0.5  # the walls' direction: edges measured per depth bin this deep (>= 0.01; <= 20.0)
  min_bin_points: 3  # a depth bin needs this many points of its wall (>= 1; <= 100000)
  max_slope_disagreement: 0.08  # the two walls' edge lines must agree in slope (tan) within this, or the direction is not trusted and the term steers at the walls' centre where they are seen (>= 0.0; <= 10.0)
  lookahead_m: 1.5  # steer towards the lane centre this far ahead (the walls' centre moved along their direction); shorter corrects an offset sooner, longer damps more (>= 0.0; <= 20.0)
  max_offset_m: 0.6  # the measured offset is clamped to +- this (> 0.0; <= 5.0)
  downsample: 8  # wall points come from every n-th row and column (walls are metres wide) (>= 1; <= 16)
obstacle:  # Obstacle stop: enough near pixels inside the robot's corridor, above the ground (metric).
  enabled: true  # check for obstacles before anything else
  near_mm: 800  # pixels nearer than this count as obstacle (> 0; <= 10000)
  min_pixels: 400  # stop when more obstacle pixels than this (given at 640x480, scaled by frame area; at most a quarter of that frame) (>= 0; <= 76800)
  corridor_half_width_m: 0.315  # obstacle pixels lie within this of the camera's centre line (Jackal 0.215 + 0.10 m) (> 0.0; <= 5.0)
  ground_clearance_m: 0.15  # only points higher than this above the ground count (ground, mount/pitch errors) (>= 0.0; <= 2.0)
  downsample: 4  # count obstacle pixels on every n-th row and column, scaled by n^2 (speed; the detector's grid at 4; 1 = every pixel); given at 640x480, a smaller frame is sampled finer (n scaled by its side) (>= 1; <= 4)
  roi_x: [0.0, 1.0]  # outer bound: columns as fractions of the width
  roi_y: [0.0, 1.0]  # outer bound: rows as fractions of the height
row_end:  # Row-end detection (:mod:`vinenav.core.rowend`): where the lane's canopy walls end ahead.
  enabled: true  # estimate the row end and fire the row-end event
  trigger_m: 4.0  # declare the row end when the walls end this close ahead (> 0.0; <= 20.0)
  release_m: 5.0  # re-arm when the walls are seen continuing beyond this (the next row); above trigger_m (> 0.0; <= 20.0)
  min_frames: 3  # frames in a row that must agree before declaring or re-arming (>= 1; <= 100)
  min_range_m: 1.0  # wall points are looked for from this far ahead ... (> 0.0; <= 20.0)
  max_range_m: 7.0  # ... to this far (stereo noise grows with the square of depth); walls that reach it continue (> 0.0; <= 20.0)
  min_height_m: 0.5  # wall points are at least this high above the ground (canopy, trunks, posts) (>= 0.0; <= 5.0)
  max_height_m: 2.0  # and at most this high (> 0.0; <= 5.0)
  max_lateral_m: 4.0  # wall points lie within this of the camera's centre line (> 0.0; <= 20.0)
  agree_fraction: 0.15  # a wall point counts only if the pixel below reads within this fraction of its depth (lone noisy readings do not) (> 0.0; <= 1.0)
  bin_m: 0.25  # the walls are followed in steps this long (>= 0.01; <= 5.0)
  min_bin_points: 2  # a step holds canopy with this many points (on the downsampled grid) (>= 1; <= 100000)
  max_gap_m: 1.0  # a gap in the walls shorter than this is a hole in the canopy, not the row end (>= 0.0; <= 10.0)
  max_wall_start_m: 4.0  # a side's canopy is a lane wall only if it starts this close ahead (canopy seen only farther off, past the row end, is the headland's edge or the next block) (> 0.0; <= 20.0)
  end_percentile: 95.0  # the walls' end: this percentile of the forward distances of the last metre of canopy (robust to depth noise) (> 0.0; <= 100.0)
  downsample: 6  # wall points come from every n-th column ... (>= 1; <= 16)
  row_step_factor: 2  # ... and every (downsample x this)-th row (along a wall depth changes from column to column; rows repeat a column's depth at other heights) (>= 1; <= 8)
  occluder_range_m: 2.0  # an object in the lane this close ahead hides the walls behind it: the frame is no row-end evidence (0 = off) (>= 0.0; <= 20.0)
  occluder_half_width_m: 0.35  # ... when its points lie within this of the camera's centre line (> 0.0; <= 5.0)
  washout_drop: 0.2  # a frame whose sampled pixels read this share less often than the median of the last trusted frames is washed out (sunlight): no row-end evidence (1 = off) (> 0.0; <= 1.0)
  washout_history: 5  # trusted frames in that median (few: at the row end the share falls steadily, and a long median would lag behind it) (>= 1; <= 1000)
  run_out: true  # single-row mode: past the row-end event, where the depth window is lost (the open headland), drive straight on to the estimated row end, then stop with the reason 'row end' (the block follower drives the headland itself)
  run_out_speed_m_s: 0.3  # the run-out's speed (capped at control.max_linear_m_s) (> 0.0; <= 2.0)
cnn:  # The CNN backup's controller: class commands, or steering from the row bearing.
  min_confidence: 0.6  # below this top probability the robot stops (a calibrated probability for models whose sidecar has a temperature) (>= 0.0; <= 1.0)
  controller: proportional  # proportional: angular = bearing_gain x the model's row bearing (models with a heading output; others use the class commands); classes: the paper's three commands (one of proportional, classes)
  bearing_gain_rad_s_per_rad: 1.2  # proportional controller: angular rad/s per rad of row bearing (>= 0.0; <= 10.0)
  bearing_linear_m_s: 0.4  # proportional controller: forward speed (>= 0.0; <= 2.0)
  bearing_filter: 0.3  # proportional controller: weight of each frame's bearing against the heading carried from the last frames on the planner's own commands (1 = the raw bearing) (> 0.0; <= 1.0)
  lateral_gain_rad_s_per_m: 0.8  # proportional controller: angular rad/s per metre of the lane offset the depth layer last measured, carried on the commands since (0 = off) (>= 0.0; <= 10.0)
  depth_filter: 0.2  # proportional controller: weight of each depth frame's lane offset and heading against the ones carried on the commands (1 = the last frame's; the lane offset of one frame is noisy) (> 0.0; <= 1.0)
  lateral_memory_s: 10.0  # proportional controller: the remembered offset's weight decays as exp(-age / this) (> 0.0; <= 600.0)
  gate: adjacent  # proportional controller: when a frame is a row to drive on: top (the top class reaches min_confidence) or adjacent (the larger of left+center and center+right reaches min_adjacent_mass: a view between two neighbouring classes is still a row); the class commands always gate on the top class (one of top, adjacent)
  min_adjacent_mass: 0.85  # gate adjacent: the least max(left+center, center+right) to drive on (uniform probabilities give 2/3) (>= 0.5; <= 1.0)
  hold_s: 3.0  # proportional controller: after a frame that passed the gate (or a depth command), frames that fail it steer on the carried heading for up to this long (0 = stop at once); the obstacle stop comes first (>= 0.0; <= 10.0)
  max_angular_rad_s: 1.0  # proportional controller: the backup's angular limit (control.max_angular_rad_s bounds it too) (>= 0.0; <= 4.0)
  left: [0.3, -0.5]  # camera points at the left side: turn right [linear, angular] (within control's limits)
  center: [0.5, 0.0]  # camera points along the row: drive forward [linear, angular]
  right: [0.3, 0.5]  # camera points at the right side: turn left [linear, angular]
  cue: fuse  # the geometric cue (the row's vanishing point in the RGB frame, vinenav.core.vanishing): off, fuse (with the network, weighted by confidence), or alone (no network needed) (one of off, fuse, alone)
  cue_weight: 1.0  # weight of the cue's confidence against the network's in fuse (>= 0.0; <= 10.0)
  cue_boundary_deg: 10.0  # the cue's class boundary: |bearing| below it is center (> 0.0; < 60.0)
planner:  # How the layers are combined.
  mode: dual  # dual (depth then CNN), depth only, or cnn only (one of dual, depth, cnn)
  model: default  # ONNX model for the CNN backup: 'default', a path, or 'none'
  max_frozen_s: 0.5  # stop when the camera is frozen this long: the same frame while the stamps advance (stamp time), or the same stamp (wall time); 0 = off (>= 0.0; <= 60.0)
  max_frame_pixels: 12582912  # depth frames with more pixels are refused (a stop), before any pixel is read (>= 256; <= 268435456)
  providers: [cpu]  # ONNX Runtime execution providers in order (cpu, cuda, tensorrt, openvino or a full name); CPU is always last; one this onnxruntime build lacks stops with the reason
  threads: 1  # CNN inference threads (the planner shares a small CPU) (>= 1; <= 64)
  trt_cache_dir: ''  # TensorRT engine cache folder (built once, reused on the next start); '' for none
block:  # Whole-block driving (:class:`vinenav.core.block.BlockFollower`): the serpentine of
  rows: 6  # rows to drive in the block (the first one included) (>= 1; <= 1000)
  skip: 1  # each headland turn goes this many lanes over (>= 1; <= 10)
  first: left  # the first turn's side (one of left, right)
  headland_m: 5.0  # headland depth: from the row ends to the headland's outer edge (>= 4.0; <= 8.0)
  row_spacing_m: 2.5  # lane centre to lane centre (the block's planting plan) (>= 1.0; <= 6.0)
  turn_speed_m_s: 0.5  # linear speed in the headland (capped at control.max_linear_m_s) (> 0.0; <= 2.0)
  min_turn_radius_m: 0.6  # the tightest turn the robot drives; a U-turn narrower than this becomes a bulb turn that uses more of the headland (>= 0.0; <= 10.0)
  exit_m: 1.2  # drive this far past the row end before turning (the footprint clears the canopy) (>= 0.3; <= 5.0)
  edge_margin_m: 0.6  # the turn stays this far from the headland's outer edge (>= 0.0; <= 5.0)
  enter_budget_m: 3.0  # after the turn, stop (and say why) when the next row's entrance is not found within this distance (> 0.0; <= 20.0)
  enter_frames: 3  # the entrance is found: window and lane walls in this many frames in a row (>= 1; <= 100)
  enter_blocked_s: 4.0  # after the turn, the obstacle stop holding the robot this long stops it for good (and says why): the entrance is blocked, or the turn ended in front of a canopy end (> 0.0; <= 600.0)
  min_row_m: 3.0  # a row end is not believed in a row's first metres (the entrance) (>= 0.0; <= 50.0)
  turn_timeout_s: 90.0  # stop (and say why) when a turn takes longer than this (> 0.0; <= 600.0)
  lookahead_m: 0.6  # the turn's pure-pursuit look-ahead (shortened on tight arcs) (> 0.0; <= 5.0)
  max_odom_jump_m: 0.5  # odometry that moves more than this beyond what the speed limit allows between two frames (or turns 0.5 rad beyond it) is implausible: stop (> 0.0; <= 10.0)
  stop_end_m: 6.0  # a planner stop for want of a window, with the walls seen ending within this ahead, is the row end (a see-through canopy's last metres; 0 = off) (>= 0.0; <= 20.0)
  wrong_row_check_m: 3.0  # this far into a row entered after a turn, its lane centre (the lane estimates placed by odometry) must lie within half a row spacing of the planned one, else stop: the wrong row, or odometry that drifted in the turn (0 = off) (>= 0.0; <= 50.0)
ros:
  start_enabled: true  # drive from start-up; false: publish nothing on cmd_topic until ~/enable (SetBool) says so (a global planner hands the row over) [start-up only]
  depth_topic: camera/aligned_depth_to_color/image_raw  # depth image topic (16UC1 millimetres; 32FC1 metres also accepted) [start-up only]
  color_topic: camera/color/image_raw  # colour image topic (rgb8, bgr8, rgba8 or bgra8) [start-up only]
  camera_info_topic: camera/aligned_depth_to_color/camera_info  # sensor_msgs/CameraInfo of the depth stream the node plans on (its K and size, scaled to the frame size); until one arrives, camera.color / camera.depth [start-up only]
  use_camera_info: true  # take the intrinsics from camera_info_topic (false: the camera.* parameters) [start-up only]
  mount_tf_frame: ''  # ROS 2 with tf2_ros only: the ground-level frame (e.g. base_footprint) whose TF to the depth frame gives camera.mount; empty: the parameters and the ground-plane estimate [start-up only]
  block_follow: false  # drive the whole block (vinenav.core.block: rows, headland turns, the block section) on odom_topic; ~/enable true starts a block from its first row [start-up only]
  odom_topic: odom  # nav_msgs/Odometry of the wheels (block_follow only) [start-up only]
  cmd_topic: cmd_vel  # velocity command topic (point it at a twist_mux / collision_monitor input) [start-up only]
  cmd_type: twist  # message type on cmd_topic: geometry_msgs TwistStamped or Twist (one of twist_stamped, twist) [start-up only]
  base_frame: base_link  # frame_id of TwistStamped commands
  state_topic: ~state  # std_msgs/String with JSON: source, d, reason, probabilities [start-up only]
  debug_image_topic: ~debug_image  # rgb8 image with the window drawn [start-up only]
  publish_telemetry: true  # typed topics per frame: ~/lateral_offset_m, ~/heading_error_rad, ~/confidence (std_msgs/Float32), ~/source (std_msgs/String); ~/row_end (std_msgs/UInt32) [start-up only]
  publish_debug_image: false  # publish the debug image (costs a copy per frame)
  queue_size: 5  # subscription queue depth (sensor-data QoS keeps the last N) (>= 1) [start-up only]
  image_reliability: best_effort  # ROS 2 only: image subscriptions' reliability (sensor-data QoS is best_effort; see fastdds_large_images.xml for full-size frames) (one of best_effort, reliable) [start-up only]
  pair_slop_s: 0.02  # depth and colour frames pair when their stamps differ by at most this (> 0.0; <= 1.0)
  watchdog_timeout_s: 0.5  # zero velocity when the newest frames are older than this (> 0.0; <= 10.0)
  watchdog_period_s: 0.1  # how often the watchdog checks (> 0.0; <= 1.0) [start-up only]
  diagnostics_period_s: 1.0  # how often diagnostics are published (> 0.0) [start-up only]
  param_poll_s: 1.0  # ROS 1 only: how often the parameter server is read for changes (> 0.0) [start-up only]
