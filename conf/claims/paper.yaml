# Every number the paper states (/work/shared/paper/smart_pharmacy_grasping.tex), stored once, with where it
# comes from. evaluation.reports.claims judges each against the measured value `measure` (a key of the measured
# dict built by evaluation.reports.paper.measured) by its `rule`:
#   at_least: ours >= paper - tol        at_most: ours <= paper + tol        within: |ours - paper| <= tol
#   same_sign: ours has the paper's sign and |ours| >= tol (a stated gain or ordering, not its size; tol is the
#              floor below which a difference is seed noise, not the paper's effect)
#   true: ours is true (a stated property)
# comparable: false + reason -> verdict "not comparable" (the check is still shown); a measure the report did not
# produce -> "not measured" with what is missing. Units: % in points, s, fps, iterations, x/10.
# Defaults for every entry unless it says otherwise:
defaults:
  rule: at_least
  tol: 1.0
  comparable: true
reasons:                       # named reasons, referenced by `reason:`
  real_photos: "the paper scores 600 real D435 photos of its own drugs; ours are synthetic rendered scenes"
  real_robot: "the paper's real UR5 and drugs; ours is the simulated MuJoCo cell"
  gpu: "the paper times on an RTX 3060 GPU; ours is onnxruntime on a 2-core CPU"
  not_built: "the project does not train this comparator (out of scope)"
  problem: "the paper does not give its waypoints or joint limits; ours are random tray->box problems"

tables:                        # a table: one claim per (row, column) cell, measure = measure.format(row=, col=)
  table1_other_models:
    source: Table 1
    text: "mask mAP50 / P / R of {row}, {col}"
    columns: [Yun, Amo, Yin, Lia, Ban, Hyd, Niu, Ory, VE, Cel, P, R]
    rows:
      YOLACT: [95.3, 96.8, 97.2, 92.3, 92.1, 85.3, 88.3, 91.7, 95.1, 92.1, 93.2, 88.3]
      SOLOv2: [96.1, 98, 96.9, 94.6, 95.3, 89.2, 92.3, 91.8, 93.5, 94.2, 91.4, 92.3]
      YOLOv7X-seg: [96.8, 97.9, 98.1, 95.2, 95.6, 85.8, 89.5, 92.4, 91.4, 93.7, 94.8, 92.7]
      YOLOv8X-seg: [97.1, 97.6, 97.9, 95.5, 96.8, 88.9, 91.8, 93.3, 92.8, 95.4, 93.5, 95.2]
      Mask-RCNN: [92.4, 95.7, 96.1, 91.4, 91.8, 85.5, 87.4, 89.2, 90.5, 92.4, 90.8, 87.8]
    measure: null
    comparable: false
    reason: not_built
  table1_yolo_easb:            # the shipped YOLO-EASB (report=segmentation)
    source: Table 1
    text: "YOLO-EASB mask mAP50 / P / R, {col}"
    columns: [Yun, Amo, Yin, Lia, Ban, Hyd, Niu, Ory, VE, Cel, P, R]
    rows:
      YOLO-EASB: [99.3, 99.5, 99.4, 98.3, 98.1, 93.8, 95.4, 96.6, 95.8, 99.2, 97.5, 95.2]
    measure: "seg.{col}"
    comparable: false
    reason: real_photos
  table2_ablation:             # the 4-variant study (report=seg_ablation), mean over seeds
    source: Table 2
    text: "{row} mask mAP50 / P / R, {col}"
    columns: [Yun, Amo, Yin, Lia, Ban, Hyd, Niu, Ory, VE, Cel, P, R]
    rows:
      YOLOv5: [96.4, 97.3, 97.2, 89.1, 92.8, 83.7, 88.3, 95.7, 91.1, 93.1, 93.8, 87.1]
      YOLOv5+E-A-SPPFCSPC: [98.7, 99.2, 98.1, 94.2, 95.8, 93.7, 95.1, 96.6, 95.3, 98.6, 97.2, 94.1]
      YOLOv5+BiFPNC: [96.8, 99.4, 97.8, 95.4, 97.3, 92.5, 94.6, 96.5, 94.5, 99.1, 97.1, 94.2]
      YOLO-EASB: [99.3, 99.5, 99.4, 98.3, 98.1, 93.8, 95.4, 96.6, 95.8, 99.2, 97.5, 95.2]
    measure: "ablation.{row}.{col}"
    comparable: false
    reason: real_photos
  table5_per_drug:             # successes per drug out of 10 (ours: successes per 10 attempts of that drug)
    source: Table 5
    text: "{col} picked in x of 10 experiments ({row} perception; ours: per 10 presented)"
    columns: [VE, Yun, Ban, Ory, Hyd, Niu, Lia, Yin, Amo, Cel]
    rows:
      learned: [10, 9, 10, 10, 10, 8, 9, 10, 10, 9]
    measure: "picking.{row}.{col}"
    comparable: false
    reason: real_robot
  table5_time:                 # minutes per experiment (10 drugs); ours: simulated minutes of episode k
    source: Table 5
    text: "time of experiment {col} / min"
    columns: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10]
    rows:
      learned: [1.56, 1.15, 1.12, 1.25, 2.10, 2.22, 2.38, 1.45, 2.06, 1.11]
    measure: "picking.{row}.time_min.{col}"
    rule: at_most
    tol: 0.0
    comparable: false
    reason: real_robot

claims:
  # --- segmentation (Section 4.2) -------------------------------------------------------------------------------
  - {id: seg_vs_yolov7_8_precision, source: "4.2 a", text: "YOLO-EASB precision 2.7 / 4.0 points above YOLOv7X / YOLOv8X-seg",
     paper: 2.7, measure: null, comparable: false, reason: not_built}
  - {id: seg_vs_maskrcnn, source: "4.2 a", text: "precision +6.7, recall +7.4 points over Mask-RCNN",
     paper: 6.7, measure: null, comparable: false, reason: not_built}
  - {id: seg_ve_lowest, source: "4.2 a", text: "VE (small target) mAP50 only 95.8 %", paper: 95.8, measure: seg.VE,
     comparable: false, reason: real_photos}
  - {id: abl_easppf_gain, source: "4.2 b", unit: points,
     text: "YOLOv5+E-A-SPPFCSPC improves on YOLOv5 by 3.4 % (= the Table-2 precision difference; mean mAP50 differs by 4.1)",
     paper: 3.4, measure: "ablation.YOLOv5+E-A-SPPFCSPC.gain_P", rule: same_sign, tol: 1.0}
  - {id: abl_bifpnc_gain, source: "4.2 b", unit: points,
     text: "YOLOv5+BiFPNC improves on YOLOv5 by 3.3 % (precision difference; mean mAP50 differs by 3.9)",
     paper: 3.3, measure: "ablation.YOLOv5+BiFPNC.gain_P", rule: same_sign, tol: 1.0}
  - {id: abl_easb_gain, source: "4.2 b", unit: points,
     text: "YOLO-EASB improves on YOLOv5 by 3.7 % (precision difference; mean mAP50 differs by 5.1)",
     paper: 3.7, measure: "ablation.YOLO-EASB.gain_P", rule: same_sign, tol: 1.0}
  - {id: abl_easb_map_gain, source: "Table 2", unit: points, text: "YOLO-EASB mean per-class mAP50 above YOLOv5 (+5.1)",
     paper: 5.07, measure: "ablation.YOLO-EASB.gain_map50", rule: same_sign, tol: 1.0}
  - {id: abl_easb_best, source: "4.2 b", unit: points,
     text: "YOLO-EASB has higher mAP than the variants with one module (margin over the better of the two)",
     paper: 1.01, measure: "ablation.YOLO-EASB.margin_map50", rule: same_sign, tol: 0.5}
  # --- grasp detection (Table 3) --------------------------------------------------------------------------------
  - {id: t3_iaffga_acc, source: Table 3, unit: "%", text: "IAFFGA-Net grasp prediction accuracy", paper: 90.2,
     measure: grasp.iaffga.acc, comparable: false, reason: real_photos}
  - {id: t3_affga_acc, source: Table 3, unit: "%", text: "AFFGA-Net grasp prediction accuracy", paper: 88.7,
     measure: grasp.study.affga.acc, comparable: false, reason: real_photos}
  - {id: t3_iaffga_vs_affga, source: Table 3, unit: points, text: "IAFFGA (focal loss) above AFFGA (BCE): +1.5 points",
     paper: 1.5, measure: grasp.study.gain_iaffga_affga, rule: same_sign, tol: 0.5}
  - {id: t3_iaffga_fps, source: Table 3, unit: fps, text: "IAFFGA-Net speed 57.2 fps", paper: 57.2,
     measure: grasp.iaffga.fps, comparable: false, reason: gpu}
  - {id: t3_affga_fps, source: Table 3, unit: fps, text: "AFFGA-Net speed 55.5 fps", paper: 55.5,
     measure: grasp.study.affga.fps, comparable: false, reason: gpu}
  - {id: t3_iaffga_faster, source: Table 3, unit: "%", text: "IAFFGA slightly faster than AFFGA (57.2 vs 55.5 fps: +3.1 %)",
     paper: 3.06, measure: grasp.study.speedup_iaffga_affga_pct, rule: same_sign, tol: 2.0}
  - {id: t3_other_methods, source: Table 3, text: "refs [asif2017, song2020, asif2019, zhou2018]: 84.1 / 85.6 / 86.3 / 87.4 %, 9.1 / 8.6 fps",
     paper: 87.4, measure: null, comparable: false, reason: not_built}
  # --- multi-stage framework (Table 4) --------------------------------------------------------------------------
  - {id: t4_iaffga_acc, source: Table 4, unit: "%", text: "IAFFGA alone: 90.2 %", paper: 90.2,
     measure: framework.grasp_only.acc, comparable: false, reason: real_photos}
  - {id: t4_seg_acc, source: Table 4, unit: "%", text: "YOLO-EASB + IAFFGA: 96.6 %", paper: 96.6,
     measure: framework.no_sr.acc, comparable: false, reason: real_photos}
  - {id: t4_full_acc, source: Table 4, unit: "%", text: "SRCNN + YOLO-EASB + IAFFGA: 97.3 %", paper: 97.3,
     measure: framework.paper.acc, comparable: false, reason: real_photos}
  - {id: t4_seg_gain, source: Table 4, unit: points, text: "segmenting first raises accuracy (+6.4 points)", paper: 6.4,
     measure: framework.gain_seg, rule: same_sign, tol: 1.0}
  - {id: t4_sr_gain, source: Table 4, unit: points, text: "SR on the frame raises accuracy further (+0.7 points)", paper: 0.7,
     measure: framework.gain_sr_frame, rule: same_sign, tol: 0.3}
  - {id: t4_iaffga_time, source: Table 4, unit: s, text: "IAFFGA alone 0.23 s per frame", paper: 0.23,
     measure: framework.grasp_only.time_s, rule: at_most, tol: 0.0, comparable: false, reason: gpu}
  - {id: t4_seg_time, source: Table 4, unit: s, text: "YOLO-EASB + IAFFGA 0.41 s per frame", paper: 0.41,
     measure: framework.no_sr.time_s, rule: at_most, tol: 0.0, comparable: false, reason: gpu}
  - {id: t4_full_time, source: Table 4, unit: s, text: "SRCNN + YOLO-EASB + IAFFGA 0.45 s per frame", paper: 0.45,
     measure: framework.paper.time_s, rule: at_most, tol: 0.0, comparable: false, reason: gpu}
  - {id: t4_time_grows, source: Table 4, unit: s, text: "each added stage adds time (0.23 -> 0.41 s: +0.18 s)", paper: 0.18,
     measure: framework.extra_time_seg_s, rule: same_sign, tol: 0.01}
  # --- super-resolution (Section 3.2.1; the paper states no PSNR figure) -----------------------------------------
  - {id: sr_better_than_original, source: "3.2.1 b", unit: dB,
     text: "improved SRCNN: better reconstruction than the original SRCNN (no figure given; ours: PSNR difference)",
     paper: 0.0, measure: sr.improved_minus_original_db, rule: at_least, tol: 0.0}
  - {id: sr_faster_than_original, source: "3.2.1 b", unit: x,
     text: "improved SRCNN: less computation than the original (no figure given; ours: CPU time ratio original / improved)",
     paper: 1.0, measure: sr.cpu_speedup, rule: at_least, tol: 0.0}
  - {id: sr_beats_bicubic, source: "3.2.1 a", unit: dB, text: "SR enhances image clarity (ours: PSNR-Y gain over bicubic)",
     paper: 0.0, measure: sr.gain_db, rule: at_least, tol: 0.0}
  # --- trajectory planning (Section 4.5, Fig. 12) ---------------------------------------------------------------
  - {id: ipso_iterations, source: "4.5", unit: iterations, text: "IPSO converges in about 25 iterations", paper: 25,
     measure: planner.ipso_iters, rule: within, tol: 10}
  - {id: pso_iterations, source: "4.5", unit: iterations, text: "standard PSO needs about 55 iterations", paper: 55,
     measure: planner.pso_iters, rule: within, tol: 15, comparable: false, reason: problem}
  - {id: ipso_efficiency, source: "4.5", unit: "%", text: "IPSO efficiency up by 45 % (fewer iterations than PSO)",
     paper: 45, measure: planner.iter_saving_pct, rule: same_sign, tol: 10.0}
  - {id: planning_saves_time, source: "4.5", unit: s, text: "planning reduces the time by 1.1 s", paper: 1.1,
     measure: planner.saved_s, rule: same_sign, tol: 0.1}
  - {id: planning_saves_1_1s, source: "4.5", unit: s, text: "the saving is 1.1 s", paper: 1.1,
     measure: planner.saved_s, rule: within, tol: 0.3, comparable: false, reason: problem}
  - {id: fig12_constraints, source: "Fig. 12 (b)", text: "velocity and acceleration of every joint within the limits",
     paper: true, measure: planner.feasible, rule: "true"}
  # --- picking (Table 5, Section 4.6) ---------------------------------------------------------------------------
  - {id: t5_total, source: "Table 5", unit: "%", text: "95 of the 100 drugs presented are picked (ours: declutter rate)",
     paper: 95.0, measure: picking.learned.declutter_pct, comparable: false, reason: real_robot}
  - {id: t5_grasp_success, source: "Table 5", unit: "%",
     text: "95 % grasp success, if each drug had one attempt (ours: successes / attempts)", paper: 95.0,
     measure: picking.learned.success_pct, comparable: false, reason: real_robot}
  - {id: t5_max_time, source: "4.6", unit: min, text: "longest of the 10 experiments: 2.38 min (250 mm/s TCP cap)",
     paper: 2.38, measure: picking.learned.time_max_min, rule: at_most, tol: 0.0, comparable: false, reason: real_robot}
  - {id: t5_mean_time, source: "Table 5", unit: min, text: "mean time per experiment 1.64 min", paper: 1.64,
     measure: picking.learned.time_mean_min, rule: at_most, tol: 0.0, comparable: false, reason: real_robot}
  - {id: t5_niu_worst, source: "4.6", unit: "x/10", text: "Niu (small cylinder) is the hardest drug: 8/10 (ours: its margin below the mean of the others)",
     paper: 1.67, measure: picking.learned.niu_deficit, rule: same_sign, tol: 0.5}
