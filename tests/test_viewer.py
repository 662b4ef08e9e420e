"""`petrel-mj view` in a real window: under a virtual X display (Debian's xvfb), the viewer
flies the vehicle with the hydrodynamics, takes a screenshot and closes cleanly."""
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

from petrel_mj import Simulation

XVFB = shutil.which("Xvfb")
pytestmark = pytest.mark.skipif(XVFB is None, reason="Xvfb is not installed (Debian package xvfb)")


def _start_xvfb(xvfb=XVFB):
    """Start Xvfb on a free display and wait until it accepts connections: with -displayfd
    the server picks the display and writes its number to the pipe once it is ready (an
    event, however long it takes to start). Returns (server, ":N"); the display is None
    when the server exits without one."""
    read, write = os.pipe()
    try:
        server = subprocess.Popen([xvfb, "-displayfd", str(write), "-screen", "0", "1024x768x24",
                                   "-nolisten", "tcp"], pass_fds=(write,),
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    finally:
        os.close(write)
    with os.fdopen(read) as pipe:
        number = pipe.readline().strip()  # "" once the server has exited
    return server, (f":{number}" if number.isdigit() else None)


@pytest.fixture(scope="module")
def display():
    server, name = _start_xvfb()
    if name is None:
        server.kill()
        server.wait()
        pytest.skip(f"Xvfb exited with status {server.returncode} before it opened a display")
    yield name
    server.terminate()
    server.wait(timeout=10)


def test_the_viewer_flies_with_the_hook_shows_the_vehicle_and_closes(display, tmp_path):
    shot = tmp_path / "view.png"
    env = {**os.environ, "DISPLAY": display}
    proc = subprocess.run([sys.executable, "-m", "petrel_mj.cli", "view", "--controls",
                           "dB=7,dlp=0.1,delta_v=0.7", "--seconds", "10", "--speed", "10",
                           "--screenshot", str(shot)],
                          env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr  # closed cleanly: no crash at exit
    assert "X Error" not in proc.stderr
    # the hydrodynamics ran: the state after 10 s is the Simulation's
    sim = Simulation()
    sim.reset({"dB": 7, "dlp": 0.1, "delta_v": 0.7})
    sim.run(10.0)
    depth = -sim.paper_state()[2]
    assert f"depth {depth:.2f} m" in proc.stdout
    assert depth < -0.5  # it rose: buoyancy from the hook (without it, it would sink)
    from PIL import Image

    image = np.asarray(Image.open(shot).convert("RGB")).astype(int)
    r, g, b = image[..., 0], image[..., 1], image[..., 2]
    hull = (r > 150) & (g > 150) & (b < 90)  # the yellow hull, followed by the camera
    assert hull.sum() > 500, hull.sum()


def test_a_screenshot_needs_seconds(display, tmp_path):
    env = {**os.environ, "DISPLAY": display}
    proc = subprocess.run([sys.executable, "-m", "petrel_mj.cli", "view", "--screenshot",
                           str(tmp_path / "x.png")], env=env, capture_output=True, text=True,
                          timeout=600)
    assert proc.returncode == 2 and "--screenshot needs --seconds" in proc.stderr
