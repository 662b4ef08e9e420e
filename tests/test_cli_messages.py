"""One line for each failure of a command (a full disk, an option out of its range, a value
too long to read) naming the file, key or option at fault; and the progress bar's time
estimate, which must not count the first step's compilation of the hook.
"""
from __future__ import annotations

import contextlib
import errno
import io
import sys
from pathlib import Path

import numpy as np
import pytest

from petrel_mj import cli, tasks
from petrel_mj.engine import hook
from petrel_mj.outputs import video
from petrel_mj.params import control_vector, load

HAS_DEV_FULL = Path("/dev/full").exists()


def _error_line(capsys, *culprits):
    """The one stderr line (no warning nor traceback beside it), naming every culprit."""
    captured = capsys.readouterr()
    lines = captured.err.splitlines()
    assert len(lines) == 1, captured.err
    line = lines[0]
    assert line.startswith("petrel-mj: error:"), line
    for culprit in culprits:
        assert culprit in line, line
    return line


def _left(directory) -> list[str]:
    return sorted(p.name for p in Path(directory).iterdir())


@contextlib.contextmanager
def _dev_full(path, mode="w", suffix=".tmp", **kwargs):
    """What ``atomic_open`` yields when the disk is full: a file whose writes fail ENOSPC."""
    with open("/dev/full", mode, **kwargs) as handle:
        yield handle


# ------------------------------------------------------------------------------ full disk
@pytest.mark.skipif(not HAS_DEV_FULL, reason="needs /dev/full")
@pytest.mark.parametrize("argv", [
    ["simulate", "--duration", "3", "--controls", "dB=7"],
    ["run", "pitch_step", "--seconds", "2"],
])
def test_full_disk_names_the_output_file(tmp_path, capsys, monkeypatch, argv):
    monkeypatch.setattr(cli, "atomic_open", _dev_full)
    out = tmp_path / "rows.csv"
    assert cli.main([*argv, "--output", str(out)]) == 2
    _error_line(capsys, f"'{out}'", "No space left on device")
    assert _left(tmp_path) == []


@pytest.mark.skipif(not HAS_DEV_FULL, reason="needs /dev/full")
def test_video_on_a_full_disk_is_one_line(tmp_path, capsys, monkeypatch):
    # ffmpeg itself writes the video into a file whose writes fail with ENOSPC
    @contextlib.contextmanager
    def full_disk(path):
        yield Path("/dev/full")

    monkeypatch.setattr(video, "_atomic_video_path", full_disk)
    out = tmp_path / "v.mp4"
    assert cli.main(["video", "helix-rudder", "--output", str(out), "--seconds", "20",
                     "--speedup", "1", "--width", "64", "--height", "48", "--no-overlay"]) == 2
    _error_line(capsys, f"cannot write video '{out}'", "No space left on device")
    assert _left(tmp_path) == []


def test_video_writer_failing_with_enospc_names_the_file(tmp_path, capsys, monkeypatch):
    def add_image(self, image):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(video.mediapy.VideoWriter, "add_image", add_image)
    out = tmp_path / "v.mp4"
    assert cli.main(["video", "helix-rudder", "--output", str(out), "--seconds", "2",
                     "--speedup", "1", "--width", "64", "--height", "48"]) == 2
    _error_line(capsys, f"cannot write video '{out}'", "No space left on device")
    assert _left(tmp_path) == []


# --------------------------------------------------------------------------- --set values
def test_set_integer_too_long_names_the_key(capsys):
    assert cli.main(["trim", "--set", "coefficients.Ya=" + "1" * 5000]) == 2
    line = _error_line(capsys, "--set", "coefficients.Ya", "5000 digits")
    assert "sys.set_int_max_str_digits" not in line and len(line) < 300


@pytest.mark.parametrize("value", ["-1.0000001", "0.9999999999999999"])
def test_set_sign_shows_every_digit(capsys, value):
    assert cli.main(["trim", "--set", f"replay.yaw_gravity_sign={value}"]) == 2
    _error_line(capsys, "--set", "replay.yaw_gravity_sign", f"got {value}")


def test_range_message_shows_every_digit():
    with pytest.raises(ValueError, match=r"100\.0000001 degC is outside the allowed range "
                                         r"\[-100, 100\] degC"):
        load().with_overrides({"hull.reference_temperature": 100.0000001})


# ----------------------------------------------------------------------------- trim
@pytest.mark.parametrize("argv, culprits", [
    (["--level-thrust", "1e300"], ["--level-thrust 1e+300", "[-17, 17] rev/s"]),
    (["--level-thrust", "10", "--dB", "1e300"], ["--dB 1e+300", "[-7, 7] N"]),
    (["--level-thrust", "10", "--pitch", "90"], ["--pitch 90", "(-90, 90)"]),
    (["--glide-angle", "-30", "--speed", "1e300"], ["--speed 1e+300", "m/s is outside its range (0, "]),
    (["--glide-angle", "95", "--speed", "0.3"], ["--glide-angle 95", "(-90, 90) deg"]),
    (["--glide-angle", "0", "--speed", "0.3"], ["--glide-angle 0", "level"]),
])
def test_trim_options_outside_their_range(capsys, argv, culprits):
    assert cli.main(["trim", *argv]) == 2
    _error_line(capsys, *culprits)  # one line: no numpy or scipy warning beside it


def test_trim_ranges_come_from_the_vehicle(capsys):
    """Table I of the vehicle given (here through --set) bounds --level-thrust; the
    reference area and the schema's buoyancy bound bound --speed."""
    wider = ["--set", "controls.n=[-20, 20]"]
    assert cli.main(["trim", *wider, "--level-thrust", "21"]) == 2
    _error_line(capsys, "--level-thrust 21", "[-20, 20] rev/s")
    assert cli.main(["trim", *wider, "--level-thrust", "18"]) == 0
    assert "inside Table I" in capsys.readouterr().out
    params = load()
    top, force = cli._trim_speed_limit(params)
    assert top <= np.sqrt(2 * force / (params.rho * params.S)) < top * 1.001
    area = ["--set", f"geometry.S={4 * params.S!r}"]  # four times the area: half the speed
    assert cli.main(["trim", *area, "--glide-angle", "-30", "--speed", repr(top * 0.6)]) == 2
    _error_line(capsys, f"--speed {top * 0.6:g}", f"(0, {cli._trim_speed_limit(params.with_overrides({'geometry.S': 4 * params.S}))[0]:g}] m/s")


def test_trim_level_flight_outside_table_one_is_a_table(capsys):
    """A level flight whose pitch-mass shift lies outside Table I is reported as such, not
    as an error about a control the user did not give."""
    assert cli.main(["trim", "--level-thrust", "17", "--dB", "7", "--pitch", "89"]) == 0
    captured = capsys.readouterr()
    assert "OUTSIDE Table I" in captured.out and captured.err == ""


# --------------------------------------------------------------------------- controls
@pytest.mark.parametrize("value", ["7", b"7", np.str_("7")])
def test_controls_must_be_numbers(value):
    with pytest.raises(ValueError, match=r"control 'dB': expected a number, got .*7"):
        control_vector({"dB": value}, load())


def test_controls_take_numpy_numbers():
    params = load()
    assert control_vector({"dB": np.float32(3.5), "n": np.int64(2), "dlp": np.array(0.1)},
                          params) == pytest.approx({"dB": 3.5, "dlp": 0.1, "delta_r": 0.0,
                                                    "n": 2.0, "delta_h": 0.0, "delta_v": 0.0})


# ------------------------------------------------------------------------- task options
@pytest.mark.parametrize("option, culprits", [
    ("target_depth=-5", ["'target_depth'", "-5", "(0, 12000] m"]),
    ("target_depth=1e9", ["'target_depth'", "1e+09", "(0, 12000] m"]),
    ("target_depth=" + "9" * 400, ["'target_depth'", "an integer of 400 digits"]),
])
def test_run_task_option_outside_its_range(tmp_path, capsys, option, culprits):
    assert cli.main(["run", "depth_hold", "--task-kwargs", option]) == 2
    _error_line(capsys, *culprits)


@pytest.mark.parametrize("name, kwargs, culprits", [
    ("depth_hold", {"target_depth": 0.0}, ["'target_depth'", "(0, 12000] m"]),
    ("profile", {"bottom": 2e4}, ["'bottom'", "(0, 12000] m"]),
    ("mode_switch", {"glide_depth": -1.0}, ["'glide_depth'"]),
    ("mode_switch", {"leg_length": 0.0}, ["'leg_length'"]),
    ("turning_circle", {"target_diameter": -40.0}, ["'target_diameter'"]),
    ("helix_rudder", {"target_diameter": 0.0}, ["'target_diameter'"]),
    ("pitch_step", {"target_pitch": 2.0}, ["'target_pitch'", "rad"]),
])
def test_task_options_have_ranges(name, kwargs, culprits):
    with pytest.raises(ValueError) as err:
        tasks.load(name, task_kwargs=kwargs)
    for culprit in culprits:
        assert culprit in str(err.value), str(err.value)


@pytest.mark.parametrize("name, kwargs, culprits", [
    ("profile", {"bottom": 0.5}, ["'bottom'", "'surface'"]),
    ("mode_switch", {"glide_depth": 1.0}, ["'glide_depth'", "'surface'"]),
    ("depth_hold", {"target_depth": "5"}, ["'target_depth'", "finite number"]),
    ("depth_hold", {"target_depth": 10 ** 400}, ["'target_depth'", "401 digits", "outside its range"]),
])
def test_task_depths_lie_below_the_surface_and_are_numbers(name, kwargs, culprits):
    with pytest.raises(ValueError) as err:
        tasks.load(name, task_kwargs=kwargs)
    for culprit in culprits:
        assert culprit in str(err.value), str(err.value)


def test_task_options_inside_their_range_build():
    env = tasks.load("depth_hold", task_kwargs={"target_depth": 20.0, "random": 0})
    assert env.task.config["target_depth"] == 20.0


# ---------------------------------------------------------------------------- progress
class _Terminal(io.StringIO):
    def isatty(self):
        return True


class _Clock:
    def __init__(self):
        self.now = 1000.0

    def __call__(self):
        return self.now


def _eta_seconds(bar) -> float:
    d = bar.format_dict
    rate = d["rate"]
    return (d["total"] - d["n"]) / rate if rate else float("nan")


def test_progress_eta_leaves_out_the_first_step(monkeypatch):
    """A first update 8 s late (the hook compiling), then 0.1 s of wall time per 10 sim s:
    the estimate is what is left at that rate, not hours."""
    stream = _Terminal()
    monkeypatch.setattr(sys, "stderr", stream)  # where the bar draws: a terminal
    bar = cli._progress(1600.0, "simulate")
    clock = _Clock()
    bar._time = clock
    bar.start_t = bar.last_print_t = clock.now
    clock.now += 8.0  # compiling the hook inside the first step
    bar.update(1.0)
    assert "?" in stream.getvalue().rsplit("\r", 1)[-1]  # no estimate from that step
    for _ in range(20):
        clock.now += 0.1
        bar.update(10.0)
    left = (1600.0 - bar.n) * 0.1 / 10.0
    assert _eta_seconds(bar) == pytest.approx(left, rel=1e-6)
    bar.close()


def test_progress_says_the_hook_is_compiling_on_a_terminal_only(monkeypatch):
    monkeypatch.setattr(hook, "installed", lambda: False)
    stream = _Terminal()
    monkeypatch.setattr(sys, "stderr", stream)
    cli._progress(10.0, "simulate").close()
    assert "compiling the hydrodynamics hook (first run of this process)" in stream.getvalue()
    monkeypatch.setattr(hook, "installed", lambda: True)
    stream = _Terminal()
    monkeypatch.setattr(sys, "stderr", stream)
    cli._progress(10.0, "simulate").close()
    assert "compiling" not in stream.getvalue()
    monkeypatch.setattr(hook, "installed", lambda: False)
    pipe = io.StringIO()  # not a terminal: nothing at all
    monkeypatch.setattr(sys, "stderr", pipe)
    bar = cli._progress(10.0, "simulate")
    bar.update(5.0)
    bar.close()
    assert pipe.getvalue() == ""


def test_video_bar_leaves_out_the_first_frame(tmp_path, monkeypatch):
    """``video`` learns its frame count with the first frame (which includes compiling the
    hook and opening the renderer): no estimate until a second frame gives a rate."""
    stream = _Terminal()
    monkeypatch.setattr(sys, "stderr", stream)
    monkeypatch.setattr(hook, "installed", lambda: False)
    clock = _Clock()
    seen = {}

    def record(name, output, *, progress, **kwargs):
        # the bar cmd_video made, which its progress callback updates
        bar = next(c.cell_contents for c in progress.__closure__
                   if isinstance(c.cell_contents, cli.tqdm))
        bar._time = clock
        bar.start_t = bar.last_print_t = clock.now
        assert "compiling the hydrodynamics hook" in stream.getvalue()
        clock.now += 8.0
        progress(1, 201)
        seen["first"] = stream.getvalue().rsplit("\r", 1)[-1]
        for done in range(2, 22):
            clock.now += 0.1
            progress(done, 201)
        seen["eta"] = _eta_seconds(bar)
        raise ValueError("stop after the bar (test)")

    monkeypatch.setattr(video, "record", record)
    assert cli.main(["video", "helix-rudder", "--output", str(tmp_path / "v.mp4")]) == 2
    assert "?" in seen["first"]
    assert seen["eta"] == pytest.approx((201 - 21) * 0.1, rel=1e-6)
