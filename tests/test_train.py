"""scripts/train.py: a few hundred steps of PPO on a task, scored against its baseline."""
import json
import sys
from pathlib import Path

import pytest

pytest.importorskip("stable_baselines3", reason="the rl extra (stable-baselines3) is not installed")
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))

import train  # noqa: E402


def test_train_writes_its_curve_summary_and_model(tmp_path, monkeypatch):
    import tempfile

    import stable_baselines3 as sb3

    out = tmp_path / "run"
    scratch = tmp_path / "temp"  # the temporary directory SB3's default logger would use
    scratch.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(scratch))
    assert train.main(["pitch_step", "--algo", "ppo", "--steps", "256", "--eval-every", "128",
                       "--eval-episodes", "1", "--episode-seconds", "6", "--output", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["task"] == "pitch_step" and summary["steps"] >= 256
    assert [c["steps"] for c in summary["curve"]][:2] == [128, 256]
    assert all(0.0 <= c["score"] <= 1.0 for c in summary["curve"])
    assert 0.0 <= summary["baseline_score"] <= 1.0 and summary["wall_s"] > 0
    assert (out / "learning_curve.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not list(scratch.glob("SB3-*"))  # no logger folder left in the temporary directory
    model = sb3.PPO.load(out / "model.zip", device="cpu")
    # the saved policy scores what the summary says on the same seeds
    score = train.policy_score(model, "pitch_step", 6.0, summary["eval_seeds"])
    assert score == pytest.approx(summary["final_score"], abs=1e-9)


def test_the_baseline_score_is_the_runs_score():
    from petrel_mj import tasks
    from petrel_mj.tasks.controllers import baseline_for, run_episode

    env = tasks.load("pitch_step", task_kwargs={"random": 1000}, environment_kwargs={"time_limit": 6.0})
    score, _ = run_episode(env, baseline_for(env))
    assert train.baseline_score("pitch_step", 6.0, [1000]) == pytest.approx(score, abs=0)


def test_bad_arguments_are_refused(capsys):
    with pytest.raises(SystemExit):
        train.main(["pitch_step", "--steps", "0"])
    assert "--steps" in capsys.readouterr().err
