"""inference.report.summarise on hand-made run logs."""

import json

from inference.report import summarise


def _write(path, rows):
    path.write_text("".join(json.dumps(r) + "\n" for r in rows))


def test_clear_time_with_perception_adds_each_look_less_the_render(tmp_path):
    ep = {"seed": 0, "per_class": {"Amo": [2, 2]}, "attempts": 2, "successes": 2, "n_objects": 2, "removed": 2,
          "wrong_in_box": 0, "sim_time_s": 60.0, "wall_s": 30.0, "end": "tray_empty"}
    looks = [{"type": "attempt", "episode_seed": 0, "kind": "grasp", "cause": "",
              "timings_ms": {"capture": 100.0, "perception_total": 3100.0}} for _ in range(2)]
    other = {**looks[0], "episode_seed": 7}  # another episode's look does not count
    _write(tmp_path / "episodes.jsonl", [ep])
    _write(tmp_path / "attempts.jsonl", [*looks, other])
    md = summarise(tmp_path, ["Amo"])
    clear = next(line for line in md.splitlines() if line.startswith("| time to clear the whole tray"))
    thinking = next(line for line in md.splitlines() if "perception wall time added" in line)
    assert "1.00 / 1.00 / 1.00 min" in clear
    assert "1.10 / 1.10 min" in thinking  # 60 s + 2 x 3 s


def test_a_resume_under_other_settings_is_refused_naming_the_key(tmp_path):
    import pytest
    from omegaconf import OmegaConf

    from datasets.errors import ConfigError
    from inference.run import check_resume, load_config

    cfg = load_config([f"out={tmp_path}", "episodes=25", "seed=0"])
    (tmp_path / "config.yaml").write_text(OmegaConf.to_yaml(cfg))
    check_resume(tmp_path, cfg)  # no finished episode yet: nothing to mix
    _write(tmp_path / "episodes.jsonl", [{"seed": 0}])
    check_resume(tmp_path, load_config([f"out={tmp_path}", "episodes=50", "seed=25"]))  # the run's shape may change
    flipped = not bool(cfg.pipeline.grasp.wall_turn)
    with pytest.raises(ConfigError, match="pipeline.grasp.wall_turn"):
        check_resume(tmp_path, load_config([f"out={tmp_path}", f"pipeline.grasp.wall_turn={flipped}"]))
