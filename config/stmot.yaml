# Parameters of stmot_node (ROS 2 parameter file). Every tracker field of stmot_ros/core/config.py and
# every node setting of stmot_ros/node/params.py can be set here; values below are the defaults.
# Use: stmot node --ros-args --params-file config/stmot.yaml  (or the launch file).
# Written by: python -m stmot_ros.node.params > config/stmot.yaml
stmot_node:
  ros__parameters:
    # --- node
    # Tracker preset the other tracker parameters start from: default (online), near-online (output held back 5 frames), vehicle or paper (start-up only).
    preset: default
    # auto: subscribe both camera/image_raw (sensor_msgs/Image) and camera/image_raw/compressed (sensor_msgs/CompressedImage) and keep the one that delivers first; raw or compressed: only that one (start-up only).
    image_transport: auto
    # Whether to subscribe to the image topics. auto = when the tracker needs pixels (the spatial or temporal feature on) or publish_debug_image is set; true = always; false = never, each detection array is then a frame of its own, with odometry and camera_info alone (start-up only).
    use_images: auto
    # Reliable QoS for image, detections, camera_info and odom instead of the sensor-data profile (best effort) (start-up only).
    reliable: false
    # Largest stamp difference (s) at which a detection array still pairs with an image.
    sync_slop: 0.0
    # Messages buffered per stream while waiting for a partner.
    sync_queue: 30
    # class_id written into results[0] of every published track (no NUL characters).
    class_id: pedestrian
    # Place tracks in the world and apply the safe distance when camera_info and odom are available.
    calibrate: true
    # Take the camera mount (height, pitch, offsets) from /tf_static (base_link -> the image's frame) when it is published; camera_height/camera_pitch otherwise.
    camera_from_tf: true
    # Camera mount height above the ground (m).
    camera_height: 1.5
    # Camera pitch below the horizon (rad, positive looks down).
    camera_pitch: 0.0
    # Seconds of odometry kept for interpolating the ego pose between samples.
    odom_buffer: 10.0
    # Largest odometry gap (s) interpolated across; beyond it calibration is skipped for the frame.
    max_odom_gap: 0.5
    # With calibration: a frame waits at most this long (s, wall time) for an odometry sample at or after its stamp, so that its ego pose is interpolated between two samples, not extrapolated, and the first frames for the first camera_info, odometry and (with camera_from_tf) camera mount (once in vain: not again); 0 never waits.
    odom_wait: 0.1
    # Overload bound: a frame whose image or detections waited longer than this (s) in the subscription queue (the node busy with earlier frames) is dropped unprocessed and counted (dropped_overload), so that latency stays bounded; 0: never dropped.
    max_queue_delay: 0.5
    # Publish tracks/markers (MarkerArray in the odom frame) when calibrated.
    publish_markers: true
    # Publish tracks/image, the input image annotated with the tracks.
    publish_debug_image: false
    # Period of /diagnostics (s) (start-up only).
    diagnostics_period: 1.0
    # Per-frame processing time (p99) above which diagnostics report WARN (ms).
    max_processing_ms: 50.0
    # With output_lag > 0: seconds without a new frame after which the frames held back are published (the stream paused or ended).
    flush_timeout: 0.5
    # Heap memory (MB) written once at start-up and kept, so that the first large images do not wait for fresh memory pages; 0: off (start-up only).
    prefault_mb: 96
    # Let set_parameters change the parameters that decide what is tracked, eliminated and reported (calibration, safe distance, confidence, NMS, every tracker field...) while the node runs; each change is logged (start-up only).
    allow_runtime_changes: false
    # --- tracker: uncomment to override the preset (values shown are the 'default' preset)
    # Detections scoring below this are dropped before anything else (detector units).
    # min_confidence: -1000000000.0
    # Detections scoring below this (detector units) are 'low': they may only extend a confirmed track in the second pass, never start one (ByteTrack's use of low scores; with second_pass off they are unused). The high threshold is the larger of this and the quantile or min_confidence; the default leaves it to those.
    # high_confidence: -1000000000.0
    # Derive the high/low score thresholds from running quantiles of the scores seen so far (per stream), because score scales differ between detectors and scenes; when false, min_confidence and high_confidence set them.
    # adaptive_confidence: true
    # Quantile of recent scores above which a detection is 'high' (first pass, may start tracks).
    # high_score_quantile: 0.2
    # Quantile of recent scores below which a detection is discarded; between low and high it may only extend an existing track in the second pass.
    # low_score_quantile: 0.0
    # Number of most recent detection scores the quantiles are taken over.
    # score_window: 500
    # Non-maximum suppression IoU threshold; 1 disables NMS.
    # nms_iou: 0.4
    # Detections of different classes that overlap above this IoU are taken for one object: the one with the lower score is dropped before tracking (a detector with a model per class may report a cyclist as a pedestrian too). Only detections at or above their class's min_confidence and min_box_height take part; 1 disables it.
    # class_nms_iou: 1.0
    # Detections lower than this (pixels) are dropped.
    # min_box_height: 0.0
    # Each detection box's width is multiplied by this about its centre before NMS and tracking, so tracks are matched and reported with the scaled boxes; for a detector whose boxes are wider than the objects by a steady factor (a lidar detector's 3D boxes projected to the image: PointRCNN's pedestrians are 1.56 times their labelled width on KITTI). The cross-class suppression compares the boxes as detected. 1 leaves the boxes as they are.
    # box_width_scale: 1.0
    # Raise detections of people near a standing camera that the detector found only in part (their legs) to a whole person's height at that foot row. While the camera stands still, a line of box height against foot row is learnt (Theil-Sen) from the confident detections; before NMS a box under height_line_ratio of the line is raised to it where the line exceeds both height_line_min_fraction of the image and the tallest box it learnt from (bottom row and centre kept, width scaled). Needs images (spatial or temporal) and image_motion_compensation: stillness comes from the previous frame's image motion (still_camera_motion). Forgotten after 5 moving frames in a row (stmot_ros.core.height_line).
    # height_line: true
    # A box under this fraction of the height line's height at its foot row is raised to it (where height_line_min_fraction and the tallest taught box allow).
    # height_line_ratio: 0.8
    # Boxes are raised only where the height line's height exceeds this fraction of the image height (and the tallest box the line was taught by): near the camera; farther away the detector finds whole people, and those who stand shorter than the line keep their boxes.
    # height_line_min_fraction: 0.5
    # Number of most recent confident detections the height line is fitted to: first fitted once 50 have come, then refitted every 5 frames that bring confident detections; the fit's cost grows as the square of this.
    # height_line_window: 400
    # Detections scoring at or above this quantile of the stream's recent scores teach the height line (those inside the image: the feet above its lower edge, the top below its upper one).
    # height_line_score_quantile: 0.5
    # Radius (m) of the safe-distance circle around the vehicle; detections placed farther are eliminated (only when a camera model and ego pose are available).
    # safe_distance: 50.0
    # Shift Kalman predictions by fx times the heading change from odometry between frames (beyond the paper; needs camera model and ego pose).
    # ego_motion_compensation: true
    # With ego_motion_compensation, also move and scale each track's predicted box by the vehicle's translation, projecting its last world foot point from the previous and the current pose (static for one step, or moving at its ground velocity: ego_motion_velocity_gain); false keeps the heading shift alone.
    # ego_motion_translation: true
    # With ego_motion_translation, each track's box foot moves over a step at its own ground velocity instead of standing: the foot's displacement between associations over the time between them (the first taken whole; one faster than 50 m/s is a jump of the box and ignored), blended into the track's velocity with this weight per association; 0 takes every object as standing. Taken as standing, a car driving ahead at the vehicle's speed is predicted to come closer every frame (docs/kitti.md).
    # ego_motion_velocity_gain: 0.2
    # Distance (m) from the vehicle, where the foot was measured, within which a track's ground velocity is applied: fully at the vehicle, linearly less with distance, not from here on (a ground position's error grows as the square of the distance; the rest of an object's apparent motion is left to the Kalman velocity); 0 takes every object as standing.
    # ego_motion_velocity_distance: 20.0
    # Place a labelled detection by its box height and its class's known size (height, and the footprint's centre; stmot_ros.core.ground_position.KITTI_SIZE_PRIORS) where the class has one, instead of by the box foot alone (eqs. 2-3): on KITTI the median distance error of cars within 40 m falls from 13 % to 5 % (docs/calibration.md).
    # size_priors: false
    # Where the odometry gives no motion (no camera model or ego pose, or a pose that did not change): estimate the camera's motion between frames from the images (corners outside the detections followed by optical flow, a similarity fitted) and move the predicted boxes by it. Uses the images only when an image feature (spatial or temporal) has them read.
    # image_motion_compensation: true
    # Width (pixels) of the grey image the camera motion is estimated on.
    # image_motion_width: 320
    # Largest world displacement (m) between a track's last position inside the safe distance and a detection outside it for the track to end there.
    # exit_gate: 3.0
    # Kalman process/initial std of position and size, as a fraction of box height.
    # std_position: 0.02
    # Kalman process std of velocity, fraction of box height per frame.
    # std_velocity: 0.004
    # Kalman measurement std of a detection's centre, and of its width and height unless the camera stands still (std_measurement_size_still), fraction of box height.
    # std_measurement: 0.15
    # While the camera stands still (see still_camera_motion), the Kalman measurement std of a detection's width and height, fraction of box height (std_measurement applies to them otherwise): a detector may place a box's centre more steadily than its extent, and on a standing camera most boxes (people walking) change size slowly, so a larger value lets the filtered size follow each detection less than the filtered position does. A moving camera grows and shrinks boxes from frame to frame, and so do objects driving towards or away from it; the vehicle preset keeps std_measurement.
    # std_measurement_size_still: 0.45
    # Search circle radius when just associated, in predicted box heights.
    # search_radius_base: 1.5
    # Growth of the search radius per unassociated frame, in box heights.
    # search_radius_growth: 0.25
    # Cap on the search radius, in box heights.
    # search_radius_max: 3.0
    # Use the spatial feature (ILDA-weighted colour histogram) in association.
    # spatial: true
    # Use the temporal feature (histogram of Horn-Schunck optical flow) in association.
    # temporal: false
    # Use the motion term (IoU of the Kalman-predicted box) in association.
    # motion: true
    # Hue bins of the colour histogram.
    # hist_bins_hue: 8
    # Saturation bins of the colour histogram.
    # hist_bins_sat: 4
    # Value bins of the colour histogram.
    # hist_bins_val: 4
    # Horizontal bands per box with a histogram each (2 = upper/lower body).
    # hist_stripes: 2
    # Frames over which a track's spatial/temporal model is averaged.
    # feature_history: 10
    # Discriminant directions ILDA keeps.
    # ilda_components: 8
    # Ridge added to the within-class scatter, relative to its mean trace.
    # ilda_regularization: 0.1
    # Mix of ILDA weights into the histogram weighting: 0 = plain histogram, 1 = pure ILDA weights.
    # ilda_blend: 0.5
    # Cosine similarity mapped to 0 in the spatial term; [floor, 1] is rescaled to [0, 1] so the term separates look-alikes.
    # spatial_floor: 0.9
    # Width (pixels) of the grey image Horn-Schunck runs on.
    # flow_width: 160
    # Horn-Schunck smoothness weight (intensity units 0..1).
    # flow_alpha: 0.1
    # Horn-Schunck iterations per frame.
    # flow_iterations: 20
    # Direction bins of the histogram of optical flow over [0, 2 pi).
    # hof_bins: 8
    # Width of the Gaussian applied to the HOF Bhattacharyya distance (eq. 6).
    # hof_sigma: 0.5
    # Fusion weight of the spatial similarity.
    # weight_spatial: 0.35
    # Fusion weight of the temporal similarity.
    # weight_temporal: 0.1
    # Fusion weight of the motion (IoU) similarity.
    # weight_motion: 0.65
    # The threshold on an assigned pair's fused similarity; what it does is set by association_rule.
    # match_threshold: 0.3
    # What match_threshold means. 'gate': pairs below it are rejected (a track and a detection so unlike are not the same object) and every match updates the track's feature models. 'paper', the paper's literal rule: every pair the Hungarian algorithm assigns inside the search circle is the track's result, and only pairs at or above the threshold update its feature models (spatial, temporal, ILDA).
    # association_rule: gate
    # Second association pass: low-score detections to unmatched tracks by IoU.
    # second_pass: true
    # Minimum IoU for a second-pass match.
    # second_pass_iou: 0.4
    # Associations needed before a track is confirmed and reported.
    # min_hits: 4
    # Associations after which a confidently detected track is confirmed early.
    # fast_confirm_hits: 1
    # A tentative track whose mean detection score reaches this quantile of the stream's recent scores is confirmed after fast_confirm_hits associations instead of min_hits; 1 disables.
    # fast_confirm_quantile: 0.9
    # Unassociated frames after which a confirmed track is removed.
    # max_age: 15
    # Unassociated frames after which a tentative track is removed.
    # max_age_tentative: 0
    # Confirmed tracks keep being reported with their Kalman-predicted box for up to this many unassociated frames (covers short detector misses); 0 reports only associated tracks. While the camera stands still, report_max_misses_still takes its place.
    # report_max_misses: 2
    # While the camera stands still (see still_camera_motion), confirmed tracks are reported with their predicted box for up to this many unassociated frames instead of report_max_misses (the per-association limit still applies): in a standing scene a missed object is mostly occluded, not gone.
    # report_max_misses_still: 6
    # The camera counts as standing still in a frame when its motion estimated from the images (image_motion_compensation) moves no image corner by more than this fraction of the image height; without such an estimate (odometry, no image, too few corners) it counts as moving. 0: never still. While still, report_max_misses_still, std_measurement_size_still and height_line apply.
    # still_camera_motion: 0.005
    # A confirmed track is reported through at most this many unassociated frames per association it has had (rounded down, and never more than report_max_misses, or report_max_misses_still while the camera stands still): a long-established track is bridged longer than a young one, which is more often a false detection; 0 applies report_max_misses to every track.
    # report_misses_per_hit: 0.25
    # Report an associated track with its detection's box rather than the Kalman-filtered box.
    # report_detection_box: false
    # A confirmed track is reported only while the mean score of its detections is at least this quantile of the stream's recent scores (suppresses persistent false detections); 0 disables.
    # report_score_quantile: 0.35
    # Frames by which the output is held back so that what follows can amend it (near-online): tracks are reported from their first frame once confirmed and short misses are interpolated; 0 is online.
    # output_lag: 0
    # Settings that differ by class, as a YAML mapping of class id to tracker fields, e.g. '{pedestrian: {min_hits: 2}}'; a class not named uses the other fields. Each class is tracked separately: a detection never extends a track of another class.
    # class_overrides: ''
