"""The 3-D view without a browser: the walking motion against the compass walker's closed-form
geometry, the scene's recorded meshcat commands, the standalone page, the loopback server."""

import base64
import dataclasses
import math
import pathlib
import re
import socket

import numpy as np
import pytest
import umsgpack

import spacetime as st
import spacetime.views.live as live
import spacetime.views.scene as scene
import spacetime.views.view as view
from spacetime.cli import main

LEG = 1.0  # m: the nominal compass walker's legs (a + b)


@pytest.fixture(scope="module")
def walk(tmp_path_factory):
    """A passive gait's results folder: the limit cycle's step, found from a short simulation."""
    folder = tmp_path_factory.mktemp("view") / "passive"
    assert main(["simulate", "passive-walker", "--steps", "3", "--quiet", "--no-report", "--out", str(folder)]) == 0
    return st.load_results(folder)


def leg_geometry(configuration):
    """Closed form of the floating compass walker (x, z, pitch, hip): foot A, hip, foot B (x, z)."""
    x, z, pitch, hip = configuration
    foot_a = np.array([x, z])
    hip_point = foot_a + LEG * np.array([math.sin(pitch), math.cos(pitch)])
    foot_b = hip_point - LEG * np.array([math.sin(pitch + hip), math.cos(pitch + hip)])
    return foot_a, hip_point, foot_b


def test_each_step_pins_its_stance_foot_on_the_slope_and_the_legs_swap(walk):
    """Step k (k = 0..3) stands on leg A for even k and on leg B for odd k, with that foot at k step
    lengths down the slope for the whole step; its absolute leg angles are the stance trajectory's
    (stance = q0, swing = q0 + q1) given to the right legs. Checked with the closed-form geometry of
    the walker, to rounding (1e-12 m, rad)."""
    played = view.motion(walk, steps=4)
    period, length = walk["period_s"], walk["step_length_m"]
    assert played.steps == 4 and played.note == ""
    assert played.step_length == pytest.approx(length, abs=1e-9)
    assert played.times[-1] == pytest.approx(4 * period, rel=1e-12)
    assert np.diff(played.times) == pytest.approx(np.full(len(played.times) - 1, 1 / view.FPS), rel=0.05)
    for time, configuration in zip(played.times, played.configurations):
        k = min(int(time // period), 3)
        stance, hip = np.array([np.interp(time - k * period, walk.t, column) for column in walk.q.T])
        foot_a, _, foot_b = leg_geometry(configuration)
        pinned, angles = (foot_a, (configuration[2], configuration[2] + configuration[3])) if k % 2 == 0 else \
            (foot_b, (configuration[2] + configuration[3], configuration[2]))
        np.testing.assert_allclose(pinned, [k * length, 0.0], atol=1e-12)
        np.testing.assert_allclose(angles, [stance, stance + hip], atol=1e-12)  # (stance leg, swing leg)


def test_the_walker_moves_continuously_through_each_heel_strike(walk):
    """Positions do not jump at a heel strike (only velocities do): between two frames no point of
    the walker moves farther than its fastest point can (the far foot: stance leg rate plus swing
    leg rate, times the leg length), times the frame time, with 50% to spare."""
    played = view.motion(walk, steps=4)
    points = np.array([np.concatenate(leg_geometry(c)) for c in played.configurations])
    speed = (np.abs(walk.v[:, 0]) + np.abs(walk.v[:, 0] + walk.v[:, 1])).max() * LEG
    assert np.abs(np.diff(points, axis=0)).max() < 1.5 * speed / view.FPS


def test_a_motion_that_does_not_repeat_itself_is_shown_as_one_step(walk):
    q = walk.q.copy()
    q[0, 0] += 0.05  # the first node no longer follows from the heel strike of the last
    trajectory = dataclasses.replace(walk.trajectory, q=q)
    played = view.motion(dataclasses.replace(walk, trajectory=trajectory), steps=4)
    assert played.steps == 1 and "does not repeat itself" in played.note
    assert played.times[-1] == pytest.approx(walk["period_s"], rel=1e-12)


def test_torque_discs_sit_on_the_actuated_joints(walk):
    """With torques at both joints (made up here: the passive gait has none), the discs are at the
    stance foot (k step lengths down the slope) and at the hip (1 m along the stance leg), their
    axis the joints' axis y, and their torques the trajectory's interpolated in time."""
    tau = np.column_stack([np.sin(walk.t), -2 * np.cos(walk.t)])
    trajectory = dataclasses.replace(walk.trajectory, tau=tau, actuated=["root_joint", "hip_joint"])
    played = view.motion(dataclasses.replace(walk, trajectory=trajectory), steps=2)
    period, length = walk["period_s"], walk["step_length_m"]
    for i, time in enumerate(played.times):
        k = min(int(time // period), 1)
        local = time - k * period
        stance = np.interp(local, walk.t, walk.q[:, 0])
        np.testing.assert_allclose(played.joint_positions[i, 0], [k * length, 0, 0], atol=1e-12)
        np.testing.assert_allclose(played.joint_positions[i, 1],
                                   [k * length + LEG * math.sin(stance), 0, LEG * math.cos(stance)], atol=1e-12)
        np.testing.assert_allclose(played.joint_axes[i], [[0, 1, 0], [0, 1, 0]], atol=1e-12)
        np.testing.assert_allclose(played.tau[i], [math.sin(local), -2 * math.cos(local)], atol=1e-3)


def scene_commands(page: str) -> list[dict]:
    """The meshcat commands embedded in a standalone page, decoded."""
    return [umsgpack.unpackb(base64.b64decode(text)) for text in re.findall(r'run\("([A-Za-z0-9+/=]+)"\);', page)]


def test_the_standalone_page_holds_the_model_and_plays_the_steps_in_real_time(walk):
    """Every visual element of the URDF is drawn (and the slope), the animation moves each of them,
    and its clips last steps x period at FPS frames per second (real time)."""
    page = view.animation_html(walk, steps=3)
    commands = scene_commands(page)
    objects = {c["path"] for c in commands if c["type"] == "set_object"}
    elements = ["stance_leg_0", "stance_leg_1", "hip_0", "swing_leg_0", "swing_leg_1"]  # the URDF's visuals
    for index, name in enumerate(elements):
        assert f"/meshcat/spacetime/body/{index:02d}_{name}/shape0" in objects
    assert "/meshcat/spacetime/slope" in objects
    (animation,) = [c for c in commands if c["type"] == "set_animation"]
    clips = {entry["path"]: entry["clip"] for entry in animation["animations"]}
    assert {f"/meshcat/spacetime/body/{i:02d}_{n}" for i, n in enumerate(elements)} <= set(clips)
    for clip in clips.values():
        last = max(key["time"] for track in clip["tracks"] for key in track["keys"])
        assert last / clip["fps"] == pytest.approx(3 * walk["period_s"], rel=1e-9)
    assert animation["options"]["repetitions"] == math.inf  # loops
    # Standalone: the viewer script is inlined and nothing names a network address to load.
    assert "MeshCat.Viewer" in page and '<script src' not in page
    assert not re.search(r"""(src|href)\s*=\s*["']?(https?:)?//""", page)


def test_the_model_is_rebuilt_from_the_results_folder(walk, tmp_path):
    walker = st.io.results_model(walk)
    assert isinstance(walker, st.walking.Walker)
    assert walker.slope == walk["slope_rad"] and walker.stance_foot == "stance_foot"
    np.testing.assert_array_equal(walker.relabel, np.array(st.walking.walker.LEGS_SWAP))
    metadata = {key: value for key, value in walk.metadata.items() if key != "model"}
    metadata["kind"] = "solve"  # a solve without a model record or a problem file: nothing to draw with
    with pytest.raises(st.ResultsError, match=r"records no model to draw the motion with"):
        st.io.results_model(dataclasses.replace(walk, metadata={**metadata, "problem_file": None}))
    broken = {**walk.metadata, "model": {**walk["model"], "urdf": "<robot name='x'><link name='a'/>"}}
    with pytest.raises(st.ResultsError, match=r"result.json: its model cannot be rebuilt: .*not well-formed XML"):
        st.io.results_model(dataclasses.replace(walk, metadata=broken))


def test_a_robot_with_meshes_is_drawn_from_its_package_paths():
    """example-robot-data's solo: package:// paths to OBJ meshes, resolved through the package folders."""
    model = st.Model.from_robot("solo", root="fixed")
    geometry = scene.visual_model(model)
    shapes = [shape for element in geometry.geometryObjects for shape, _ in scene.meshcat_shapes(element, model.source)]
    assert len(shapes) == len(geometry.geometryObjects) == 13
    assert all(type(shape).__name__ == "MeshGeometry" and shape.contents for shape in shapes)


# --- the live server ---------------------------------------------------------------------------
def listening_addresses(port: int) -> set[str]:
    """Local addresses of the TCP sockets listening on `port`, from the kernel's table (Linux)."""
    addresses = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            lines = open(table).read().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            local, state = line.split()[1], line.split()[3]
            address, hex_port = local.rsplit(":", 1)
            if int(hex_port, 16) == port and state == "0A":  # 0A: LISTEN
                addresses.add(address)
    return addresses


@pytest.mark.slow
def test_the_server_takes_another_port_when_one_is_in_use_and_listens_on_loopback_only(walk, capsys):
    with socket.socket() as blocker:
        blocker.bind(("127.0.0.1", 0))
        blocker.listen()
        taken = blocker.getsockname()[1]
        with view.live_view(walk, port=taken) as live:
            port = int(re.match(r"http://127\.0\.0\.1:(\d+)/static/$", live.url).group(1))
            assert port != taken
            addresses = listening_addresses(port)
            if not addresses:
                pytest.skip("no /proc/net/tcp to read the listening address from")
            assert addresses == {"0100007F"}  # 127.0.0.1, and no other interface
            assert listening_addresses(int(live.zmq_url.rsplit(":", 1)[1])) == {"0100007F"}
            # Attach from the command line: the scene is sent to that server, which keeps it.
            code = main(["view", str(walk.folder), "--zmq-url", live.zmq_url, "--no-browser", "--steps", "2"])
            out = capsys.readouterr().out
            assert code == 0 and f"meshcat viewer at {live.url}" in out
            scene = live.window.get_scene()
            assert "fetch(" in scene and len(re.findall("base64,", scene)) > 10


def test_attaching_to_no_server_is_a_clear_error(walk, monkeypatch, capsys):
    monkeypatch.setattr(live, "SERVER_REPLY_TIMEOUT", 0.3)
    with socket.socket() as probe:  # a port nobody listens on
        probe.bind(("127.0.0.1", 0))
        free = probe.getsockname()[1]
    code = main(["view", str(walk.folder), "--zmq-url", f"tcp://127.0.0.1:{free}", "--no-browser"])
    assert code == 2
    assert capsys.readouterr().err == (f"spacetime: error: no meshcat server answers at tcp://127.0.0.1:{free} "
                                       "(waited 0.3 s); start one with `meshcat-server`, or leave --zmq-url "
                                       "out to start one\n")


def test_viewing_a_missing_folder_is_a_clear_error(tmp_path, capsys):
    assert main(["view", str(tmp_path / "nowhere"), "--no-browser"]) == 2
    assert capsys.readouterr().err == f"spacetime: error: {tmp_path / 'nowhere'}: no such results folder\n"


@pytest.mark.slow
def test_the_view_command_serves_until_interrupted(walk):
    """`spacetime view DIR` prints the address, serves the viewer's page there, and on Ctrl+C
    (SIGINT) stops its server and exits 0."""
    import os
    import signal
    import subprocess
    import sys
    import urllib.request

    environment = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [
        str(pathlib.Path(st.__file__).resolve().parent.parent), os.environ.get("PYTHONPATH")]))}
    command = subprocess.Popen([sys.executable, "-m", "spacetime.cli", "view", str(walk.folder), "--no-browser"],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=environment)
    try:
        lines = [command.stdout.readline() for _ in range(2)]
        url = re.match(r"spacetime: meshcat viewer at (http://127\.0\.0\.1:\d+/static/)\n", lines[0]).group(1)
        assert lines[1] == "spacetime: serving until Ctrl+C\n"
        with urllib.request.urlopen(url, timeout=10) as page:
            assert page.status == 200 and b"MeshCat.Viewer" in page.read()
        command.send_signal(signal.SIGINT)
        assert command.wait(timeout=20) == 0
        port = int(url.split(":")[2].split("/")[0])
        assert not listening_addresses(port)  # the server is gone with the command
    finally:
        if command.poll() is None:
            command.kill()
            command.wait()


@pytest.mark.slow
def test_port_zero_serves_on_a_free_port_and_the_url_names_it(walk):
    """--port 0 asks the system for any free port: the URL names the port the page is served on
    (meshcat wrote the one asked for, ":0"), and that port listens on loopback."""
    import urllib.request

    with view.live_view(walk, port=0) as live:
        port = int(re.match(r"http://127\.0\.0\.1:(\d+)/static/$", live.url).group(1))
        assert port != 0
        with urllib.request.urlopen(live.url, timeout=10) as page:
            assert page.status == 200 and b"MeshCat.Viewer" in page.read()


@pytest.mark.parametrize("port", [-1, 65536, 70000, True, 7000.5])
def test_a_port_out_of_range_is_refused_before_a_server_starts(walk, port):
    with pytest.raises(st.SpacetimeError, match=r"meshcat server: port must be an integer from 0 to 65535"):
        view.start_server(port)


def test_a_malformed_zmq_address_is_one_error(walk):
    """The Python API, which argparse does not guard: a ZMQError becomes one SpacetimeError line."""
    with pytest.raises(st.SpacetimeError, match=r"cannot connect to a meshcat server at 'localhost:6000' "
                                                r"\(Invalid argument\); expected an address such as tcp://127.0.0.1:6000"):
        view.live_view(walk, zmq_url="localhost:6000")


def server_children(pid: int) -> list[int]:
    """The meshcat servers (spacetime.views.meshcat_server) that process `pid` started."""
    found = []
    for entry in pathlib.Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            status = (entry / "status").read_text()
            command = (entry / "cmdline").read_bytes()
        except OSError:
            continue
        ppid = int(re.search(r"^PPid:\s+(\d+)", status, re.M).group(1))
        if ppid == pid and b"spacetime.views.meshcat_server" in command:
            found.append(int(entry.name))
    return found


def running(pid: int) -> bool:
    """Whether `pid` is a live process (a zombie, ended and not yet reaped, does not count)."""
    try:
        state = re.search(r"^State:\s+(\S)", pathlib.Path(f"/proc/{pid}/status").read_text(), re.M).group(1)
    except (OSError, AttributeError):
        return False
    return state not in ("Z", "X")


@pytest.mark.slow
@pytest.mark.skipif(not pathlib.Path("/proc/self/status").exists(), reason="reads processes from /proc (Linux)")
def test_the_meshcat_server_ends_with_the_view_command_even_on_sigkill(walk):
    """`spacetime view` killed with SIGKILL (no Python cleanup runs) must not leave its meshcat
    server running: the server watches its parent and exits when it is gone. The deadline is a
    generous bound on the server's 0.25 s poll, not a timing claim."""
    import os
    import signal
    import subprocess
    import sys
    import time

    from conftest import subprocess_environment

    command = subprocess.Popen([sys.executable, "-c", "import sys; from spacetime.cli import main; sys.exit(main())",
                                "view", str(walk.folder), "--no-browser"], stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True, env=subprocess_environment())
    servers = []
    try:
        assert command.stdout.readline().startswith("spacetime: meshcat viewer at ")
        servers = server_children(command.pid)
        assert len(servers) == 1, servers
        assert running(servers[0])
        os.kill(command.pid, signal.SIGKILL)
        command.wait(timeout=20)
        deadline = time.monotonic() + 30
        while running(servers[0]) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not running(servers[0]), "the meshcat server outlived the killed view command"
    finally:
        if command.poll() is None:
            command.kill()
            command.wait()
        for server in servers:
            if running(server):
                os.kill(server, signal.SIGKILL)
