# python -m evaluation report=framework [report.models_dir=models] [report.limit_scenes=50]
# The paper's Table 4: the multi-stage framework per frame on the test scenes, each row a pipeline of
# conf/pipeline/ (the same stages `python -m inference` runs): IAFFGA alone (letterboxed full scene),
# YOLO-EASB + IAFFGA (segment -> select -> crop -> grasp), SRCNN + YOLO-EASB + IAFFGA with SR on the whole
# frame and on the target crop. Accuracy: the grasp on the selected target is correct by the rectangle metric
# against that target's positive rectangles (meta.json); a frame with no grasp, a selected mask matching no
# drug, or a target without a positive counts as a miss. Per-scene results are cached (resumable).
module: framework
data_root: ${paths.data_dir}/synth/v2
auto_generate: ${paths.synth_default}   # missing default data_root -> generated on first use; null: never
split: test
limit_scenes: null          # the first N test scenes (null: all)
models_dir: null            # null: models/ when it holds every card, else the shipped weights/
                            # model cards (yolo_easb.json, iaffga.json, srcnn.json) unless models.* says otherwise
models: {}                  # e.g. {grasp: iaffga.json}: overrides of pipeline.models
threads: 2                  # onnxruntime intra-op threads (Table 4 time per frame on 2 threads)
match_iou: 0.5              # a selected mask is a drug when its IoU with that drug's visible mask is >= this
pipeline_overrides:         # Hydra overrides every row's pipeline is composed with. Table 4 judges the paper's
  - pipeline.grasp.wall_turn=false  # method by labelled rectangles; the wall turn (ours, on in the cell) picks
                            # drugs along the wall whose labels hold no positive (README, "turned a quarter")
  - pipeline.grasp.centre_slide=false  # ours too (on in the cell): Table 4 scores the network's own candidates
rows:                       # row name -> conf/pipeline/<name>.yaml, or {pipeline, models: {role: card}}
  IAFFGA: grasp_only        # the letterboxed full scene; the pipeline names the scene-trained iaffga_scene.json
  YOLO-EASB + IAFFGA: no_sr
  SRCNN (frame) + YOLO-EASB + IAFFGA: paper
  SRCNN (crop) + YOLO-EASB + IAFFGA: sr_crop
