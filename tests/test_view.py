"""`swarm view`: the web viewer served on loopback (works without a display), fetched from
127.0.0.1 as a browser would; the native viewer refused without a display."""

import os
import signal
import socket
import subprocess
import sys
import urllib.request

import pytest

import swarm
from swarm.cli import main
from swarm.outputs.recording import write_recording

FIELD = swarm.Triangle(1.02, 0.55, 0.59, phi0=0.3)


@pytest.fixture(scope="module")
def rrd(tmp_path_factory):
    pop = swarm.Population(l1=[13.2, 13.0], l2=17.0, c1=8.1, c2=9.8)
    tr = swarm.simulate(pop, FIELD, 0.0, FIELD.period, samples=21)
    path = tmp_path_factory.mktemp("view") / "two.rrd"
    write_recording(path, tr, pop, FIELD, groups=[("A", [0, 1])], scenario_name="two")
    return path


def test_web_viewer_serves_the_page_on_loopback(rrd):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}  # headless
    proc = subprocess.Popen([sys.executable, "-m", "swarm", "view", str(rrd), "--web", "--port", "0",
                             "--stop-after", "300"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=env)
    try:
        line = proc.stdout.readline()  # printed once the page answers
        assert line.startswith(f"serving {rrd} at http://127.0.0.1:"), line + proc.stderr.read()
        url = line.split(" at ", 1)[1].strip()
        assert "url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A" in url  # the page is told where the recording is
        with urllib.request.urlopen(url, timeout=30) as page:
            assert page.status == 200
            html = page.read().decode()
        assert "<html" in html and "web viewer" in html.lower()
    finally:
        proc.send_signal(signal.SIGINT)  # Ctrl-C
        rest, err = proc.communicate(timeout=60)
    assert proc.returncode == 0, err
    assert f"stopped serving {rrd}" in rest
    port = int(url.split("127.0.0.1:", 1)[1].split("/", 1)[0])
    with pytest.raises(OSError):  # the viewer is gone with the command, not left behind
        socket.create_connection(("127.0.0.1", port), timeout=5).close()


def test_web_viewer_stops_by_itself(rrd, capsys):
    assert main(["view", str(rrd), "--web", "--port", "0", "--stop-after", "0.5"]) == 0
    out = capsys.readouterr().out
    assert out.startswith(f"serving {rrd} at http://127.0.0.1:") and f"stopped serving {rrd}" in out


def test_native_viewer_without_display_points_to_web(rrd, capsys, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    if sys.platform in ("darwin", "win32"):
        pytest.skip("a native window always has a display here")
    assert main(["view", str(rrd)]) == 2
    err = capsys.readouterr().err
    assert "no display" in err and "--web" in err and "Traceback" not in err


@pytest.mark.parametrize("name, message", [("missing.rrd", "no such file"), ("notes.txt", "not a .rrd file")])
def test_view_bad_input_exits_2(tmp_path, capsys, name, message):
    if name.endswith(".txt"):
        (tmp_path / name).write_text("hello")
    assert main(["view", str(tmp_path / name), "--web", "--port", "0"]) == 2
    assert message in capsys.readouterr().err


def test_port_in_use_is_one_line(rrd, capsys):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        assert main(["view", str(rrd), "--web", "--port", str(port), "--stop-after", "5"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("swarm view: error: recording:") and "Traceback" not in err


def test_ctrl_c_right_after_the_address_still_ends_serving_cleanly(rrd):
    """Ctrl-C may come as soon as the address is printed (a user, or a script, reading the first
    line): serving ends with exit 0 from that line on, never as an interrupted command."""
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    for _ in range(3):
        proc = subprocess.Popen([sys.executable, "-m", "swarm", "view", str(rrd), "--web", "--port", "0",
                                 "--stop-after", "300"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                env=env)
        line = proc.stdout.readline()
        proc.send_signal(signal.SIGINT)
        rest, err = proc.communicate(timeout=60)
        assert line.startswith("serving ") and proc.returncode == 0, err
        assert f"stopped serving {rrd}" in rest
