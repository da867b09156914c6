# python -m evaluation report=picking [report.episodes=10] [report.runs.learned=outputs/infer/<run>]
# The paper's Table 5 in the simulated cell: `python -m inference` episodes (10-drug piles) for each perception;
# successes per drug, time per experiment, grasp success and declutter rates. Each perception runs into
# <report_dir>/<perception>/ (resumable: finished seeds are skipped), or reads a finished run folder (runs.*).
module: picking
perceptions: [oracle, learned]
episodes: 10                # the paper's 10 experiments of 10 drugs
seed: 0
classes: [VE, Yun, Ban, Ory, Hyd, Niu, Lia, Yin, Amo, Cel]  # one of each drug per pile, as the paper's
                            # experiments (each drug presented 10 times in 10 episodes); null: n_drugs random ones
n_drugs: 10                 # used when classes is null
models_dir: null            # null: models/ when it holds every card, else the shipped weights/
                            # learned perception: yolo_easb.json, iaffga.json, srcnn.json
runs:                       # a finished `python -m inference` run folder per perception (read, not run)
  oracle: null
  learned: null
overrides: [record=false]   # more `python -m inference` overrides for every run (e.g. planner=ipso)
