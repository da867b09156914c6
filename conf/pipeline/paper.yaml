# The paper's full multi-stage pipeline (Table 4, last row): SR + YOLO-EASB + selection + IAFFGA-Net.
stages:
  sr:
    where: frame              # off | frame (320x240 -> 640x480 before segmentation, the paper) | crop
  segmentation: true          # false: grasp detection on the full scene (Table 4 row "IAFFGA")
selection:
  method: auto                # auto (oracle perception: oracle, learned: score) | score | oracle | confidence
  w_vis: 1.0                  # grasp score X = w_vis V + w_edge E - w_overlap O + w_height H
  w_edge: 0.25                # (inference/selection.py; weights chosen on v2 val scenes, the paper gives none)
  w_overlap: 2.0
  w_height: 0.5
  edge_ref: 60.0
  ring_px: 3
  overlap_depth_tol_m: 0.004
  height_ref_m: 0.08
  floor_z_m: 0.0
  face_tolerance: 0.15
  min_area_px: 30
grasp:
  margin_m: 0.006             # opening = object width + margin (the labels' footprint test: 2 x 2.5 mm clearance)
  stroke_m: 0.085
  top_k: 3                    # grasp candidates tried per target
  depth_check:                # learned perception: draw the network's top-k, try first those whose finger
    enabled: false            # footprints are free in the depth image (inference/grasp_check.py; not in the paper)
    top_k: 10
    min_distance: 5
    threshold: 0.05
    slide_px: [4, 8, 12]      # all blocked: slide the first candidates along their jaws ...
    slide_candidates: 5       # ... (these many), the first free slide goes first
    blocked_order: clearance  # then the blocked ones by room for the fingers | score
  wall_clearance_m: 0.004      # open fingers stay this far inside the tray walls (a grasp nearer is not tried)
  pad_width_m: 0.02            # finger footprint (conf/robot/gripper.yaml)
  finger_thickness_m: 0.01
  equator_tolerance_m: 0.003  # a lying cylinder's grasp needs the finger tips within this of its equator
  min_insertion_m: 0.005      # a grasp whose finger tips cannot get this far below the target's top (a taller
                              # neighbour under a finger) is not tried: the jaws would close above the drug
  top_continuation_m: 0.0     # not in the paper: > 0, the jaws centre on the target's chord past its mask over the
                              # depth at its top height (within this; inference/grasp_pose.py mask_chord), so a mask
                              # missing part of a box's top puts no finger onto it; 0 = the mask only (a tie in the
                              # cell with 0.004: README, "The target's top from the depth")
  top_fallback: "off"         # not in the paper, learned perception: one more candidate, closing across the short
                              # side of the target's top grown over the depth at its height (inference/top_grasp.py),
                              # after the net's candidates all closed along the drug's length (span) | after any
                              # failure (any) | never (off; span with top_continuation_m 0.004 tied, any lost)
  top_fallback_tolerance_m: 0.004
  wall_turn: true             # not in the paper, learned perception: a net candidate whose finger would touch a tray
                              # wall is tried again at the same centre, the jaws turned a quarter (closing along
                              # the wall: a round top, a lying cylinder's end caps). 50 learned seeds, off / on:
                              # 97.6 / 97.0 % grasp success, 100 / 74 pushes, trays over 1.5 min 9 / 4 (README)
  jaw_class_check: true       # learned perception: once closed, the jaw gap can re-name the target (ours: the
                              # segmenter's Niuhuang/Vitamin E confusion is 5 mm apart at the jaws); false = off
  jaw_pad_press_m: 0.0007     # gap = drug width - this (pads press in; measured on the cell's four cylinders)
  jaw_class_tolerance_m: 0.0015  # a class explains the gap when one of its sizes is this close
  jaw_class_shapes: [cylinder]   # re-name only these shapes: a box's gap depends on the faces the pads met
                                 # (with [box, cylinder], 3 of 4 judged box re-names were wrong in 50 episodes)
  defer_tilt_deg: 20.0        # drugs whose top tilts more (leaning on a neighbour) are tried last; 0 = off
  centre_slide: true          # not in the paper, learned perception: the net's best candidate slid along its jaws to
                              # the mask's centre is tried first, where its finger footprints are free in the depth
                              # (an off-centre grip lets a leaning drug turn out of the jaws: stop 37's forensics).
                              # 100 learned piles, off / on: 95.7 / 96.0 % grasp success, 97.2 / 98.3 % declutter,
                              # 13 / 4 drugs lost (README, "The best candidate slid to the body's centre")
  oracle_recheck_footprints: true  # perception=oracle: redo the labels' finger test without the target's own
                              # pixels (its side faces, seen in perspective, block even a lone drug)
  oracle_end_caps: true       # perception=oracle: add end-cap grasps of lying short cylinders (inference/oracle_grasps.py)
motion:                       # heights chosen by measurement (issue 10: outputs/cycle); old values in ()
  approach_m: 0.05            # pre-grasp above the grasp (0.08)
  tip_clearance_m: 0.011
  lift_m: 0.02                # lift-off above the grasp (0.10); at least rim + hanging drug + rim_clearance
  set_down_m: 0.02            # set-down above the place pose (0.06); ditto over the box rim
  place_clearance_m: 0.015    # drug bottom above the box floor at the release (TCP >= robot.place_height_m)
  rim_clearance_m: 0.01       # hanging drug above the tray wall / box rim at lift-off / set-down (0.03)
  retreat_m: 0.0              # 0: no retreat; the capture happens at the place pose, out of view (0.08)
  approach_rise_m: 0.02       # the approach's first via point: straight up out of the box (0: the midpoint)
  approach_rise_lead_m: 0.02  # ... and this far toward the tray (0: straight up)
  lift_lead_m: 0.02           # the lift-off knot also this far toward the box (0: straight above the grasp) ...
  set_down_lead_m: 0.04       # ... the set-down this far back toward the tray: the base turns at the knots, the
                              # quintic no longer bulges up (fastest of leads / vertical that clears the rims)
  min_rise_m: 0.06            # a transfer counts only if the TCP rises this far above the grasp (lift judged at 5 cm)
  slot_pitch_m: 0.06          # release points spread over the box (inference.motion.PLACE_SLOT_ORDERS)
  slot_order: downstream_last # the order they are used in: downstream_last | corners (before) | near_first;
                              # measured over 50 seeds in the README ("Pick and place")
  via_height_m: 0.20          # the midpoint via's height when approach_rise_m = 0
  time_optimal: true          # not in the paper: fly each 3-5-3 path along its time-optimal time law
                              # (inference/planner/retime.py, TOPP-RA, certified limits); false = the 3-5-3's timing
  set_down_guard_m: 0.005     # the set-down into the box stops on contact (TCP lag > 5 mm: the fingers or the drug
                              # met the drugs already there) and releases there; 0 = a tracking fault
  end_speed_m_s: 0.15         # with time_optimal: TCP cap on each motion's first / last segment where it ends over
                              # the tray or the box, among the drugs (0 = the 250 mm/s cap throughout); stop 36:
                              # 0.10 -> 0.15 (README, "Pick and place": the end-segment cap)
  box_exit_speed_m_s: 0.25    # with time_optimal: TCP cap on the approach's rise out of the box after a release (the
                              # jaws open, nothing held; 0 = end_speed_m_s)
  empty_rise_speed_m_s: 0.25  # with time_optimal, not in the paper: the same for the rise at the start of the push's
                              # way back (closed fingers beside the pushed drug) and of a recovery (jaws opened)
  lift_off_speed_m_s: 0.0     # with time_optimal, not in the paper: TCP cap on the transfer's lift-off (the drug in
                              # the jaws); 0 = end_speed_m_s; 0.10 measured in stop 37: no fewer slips, slower (README)
  shape_end_ratio: 1.0        # with time_optimal: also try each 3-5-3 path with its end segment times x this (a
                              # flatter path through the same waypoints), taken where faster and clear of the rims
                              # and the pile (MotionPlanner.fingers_clear); 1 = the planner's own path only
  mixed_heights: true         # not in the paper: also try the transfer with one knot low, the other over the box's
                              # recorded pile (or the tray wall), not only both low or both high
push:                         # inference/push.py: press-and-drag a drug that offers no grasp (a wall, a neighbour)
  enabled: true
  distance_m: 0.05            # drag length (shorter where the closed fingers would reach a wall)
  press_m: 0.01               # finger tips below the top seen in the (noisy) depth (ours: 0.005 before; 0.015 made the drag lag 20 mm)
  wall_zone_m: 0.05           # walls this near the drug's footprint set the drag direction
  lift_m: 0.04
  park_y_m: -0.22             # not in the paper: back to a park pose beside the tray (world y, the robot's side;
                              # the arm off the tray floor in the camera view, tests/test_push.py) for the next
                              # capture, not to the box: 2.4 s less a push with the next approach; 0 = the box
  park_height_m: 0.10         # the park pose's TCP above the tray floor
  max_per_episode: 10
  max_per_target: 2
  limit_learned_by_class: false  # learned instances have no simulator id: true counts their pushes per class
                              # (0.6 pt less declutter, 6 fewer pushes in 50 episodes); false: by place (below)
  same_drug_m: 0.02           # not in the paper: a learned instance within this of an earlier pushed one of its class
                              # is that drug for max_per_target (found again where a push left it); 0 = only max_per_episode
  covered_fallback: true      # not in the paper: no on-top drug pushable (oracle's on_top) -> try the covered ones
                              # (a tilted box resting on another can count as covered; stop 35: oracle seeds 72, 75)
box_packing:                  # inference/box_packing.py, not in the paper: where in the box each drug is released
  enabled: true               # the cell remembers what it released (a height map of the box floor): the next drug
                              # goes to the lowest free spot, upstream first, above the pile there, and the
                              # transfer keeps its hanging drug above the pile; false: the fixed slots (slot_order)
  cell_m: 0.005               # height-map cell
  wall_margin_m: 0.012        # footprint edge to the inner walls
  gap_m: 0.005                # recorded footprints this much larger on every side
  level_m: 0.01               # supports within this of each other count as equally low
  align: true                 # turn the drug about the TCP to line up with the box walls (at most 45 deg)
  turns_deg: [0.0, 90.0]      # turns tried at the release, from the aligned one (align) or as carried
  toward_tray_m: 0.06         # release point at most this far from the box centre toward the tray (the arm at
                              # the capture pose stays off the tray floor in the camera view)
  sweep_clearance_m: 0.01     # hanging drug above the recorded pile inside the box
  descent_radius_m: 0.05      # the final descent (this near the release point) is not checked against the pile
  fill_from: upstream         # which end fills first along the arrival direction: upstream (the tray side; later
                              # drugs are flown over the earlier ones) | downstream (nothing is flown over)
models:
  dir: null                   # null: models/ when it holds these cards, else the shipped weights/ (inference/model_dir.py)
  segmenter: yolo_easb.json   # model cards written by python -m training.export
  grasp: iaffga.json
  sr: srcnn.json
  threads: 2
