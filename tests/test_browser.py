"""In a real browser (headless Chromium, no network needed): the report written by
`spacetime solve downhill-walk` and a live meshcat server both render the walker, play it, and
load nothing from the network; the report's plots are there.

Without chromium these tests skip, except when the environment variable CI is set: then they fail,
so that CI cannot pass without running them (.ci/run installs Debian's chromium).
"""

import os
import xml.etree.ElementTree as ET

import numpy as np
import pytest

import spacetime as st
from chromium import Chromium, find_chromium
from spacetime.cli import main
from spacetime.views.plots import plots_for

WIDTH, HEIGHT = 1000, 700
REPORT_FRAME = "document.getElementById('animation').contentWindow"
URDF = os.path.join(os.path.dirname(__file__), "..", "models", "compass_walker.urdf")
pytestmark = pytest.mark.slow  # a solve, then a browser per test: about 8 s each


@pytest.fixture(scope="module")
def chromium_path():
    path = find_chromium()
    if path is None:
        message = "chromium is not installed (Debian: apt-get install chromium)"
        if os.environ.get("CI"):
            pytest.fail(f"{message}; CI must run the browser tests")
        pytest.skip(message)
    return path


@pytest.fixture
def browser(chromium_path):
    with Chromium(chromium_path, WIDTH, HEIGHT) as chromium:
        yield chromium


@pytest.fixture(scope="module")
def solved(tmp_path_factory, chromium_path):
    """The README's command, `spacetime solve downhill-walk`, at 40 nodes: it writes the report."""
    folder = tmp_path_factory.mktemp("browser") / "walk"
    assert main(["solve", "downhill-walk", "--nodes", "40", "--quiet", "--out", str(folder)]) == 0
    assert (folder / "report.html").is_file()
    return st.load_results(folder)


def wait_for_scene(browser, frame: str) -> None:
    browser.wait_until(f"(() => {{ try {{ const v = {frame}.viewer; return v.animator.duration > 0 && "
                       "Object.keys(v.scene_tree.find(['meshcat', 'spacetime', 'body']).children).length > 0 } "
                       "catch (e) { return false } })()")


def body_objects(browser, frame: str) -> dict[str, str]:
    """Drawn visual elements: name -> three.js type of their first shape."""
    return browser.evaluate(f"""(() => {{
        const body = {frame}.viewer.scene_tree.find(['meshcat', 'spacetime', 'body']);
        const out = {{}};
        for (const [name, node] of Object.entries(body.children))
            out[name] = node.children['shape0'].children['<object>'].object.type;
        return out }})()""")


def walker_box(browser, frame: str, offset: str) -> np.ndarray:
    """The walker's bounding box on the screen (x0, y0, x1, y1 px): its meshes' corners projected."""
    return np.array(browser.evaluate(f"""(() => {{
        const w = {frame}, v = w.viewer, o = {offset};
        const canvas = v.renderer.domElement.getBoundingClientRect();
        let box = [Infinity, Infinity, -Infinity, -Infinity];
        v.scene_tree.find(['meshcat', 'spacetime', 'body']).object.traverse(mesh => {{
            if (!mesh.geometry) return;
            mesh.geometry.computeBoundingBox();
            const b = mesh.geometry.boundingBox;
            for (const x of [b.min.x, b.max.x]) for (const y of [b.min.y, b.max.y]) for (const z of [b.min.z, b.max.z]) {{
                const p = mesh.localToWorld(b.min.clone().set(x, y, z)).project(v.camera);
                const px = o.x + canvas.left + (p.x + 1) / 2 * canvas.width, py = o.y + canvas.top + (1 - p.y) / 2 * canvas.height;
                box = [Math.min(box[0], px), Math.min(box[1], py), Math.max(box[2], px), Math.max(box[3], py)];
            }}
        }});
        return box }})()"""))


def gui_box(browser, frame: str, offset: str) -> np.ndarray:
    r = browser.evaluate(f"(() => {{ const r = {frame}.viewer.gui.domElement.getBoundingClientRect(), o = {offset}; "
                         "return [o.x + r.left, o.y + r.top, o.x + r.right, o.y + r.bottom] })()")
    return np.array(r)


def check_the_walker_renders_and_walks(browser, frame: str, offset: str, period: float) -> None:
    """The scene holds the URDF's visuals; playing advances the animation clock; the canvas shows
    the orange swing leg; screenshots at two instants of the step differ, and only where the
    walker is at those instants (meshcat's menu, whose time counter changes, set aside)."""
    visuals = len(ET.parse(URDF).getroot().findall("link/visual"))
    objects = body_objects(browser, frame)
    assert len(objects) == visuals == 5 and set(objects.values()) == {"Mesh"}
    assert browser.evaluate(f"{frame}.viewer.scene_tree.find(['meshcat', 'spacetime', 'slope']).object.children.length") == 1
    animator = f"{frame}.viewer.animator"
    browser.evaluate(f"{animator}.play()")
    first = browser.evaluate(f"{animator}.time")
    browser.wait_until(f"{animator}.time > {first} + 0.1", timeout=10)  # real-time playback advances
    browser.evaluate(f"{animator}.pause()")
    shots, boxes = [], []
    for instant in (0.2 * period, 0.55 * period):  # mid-swing, then past mid-stance: the legs have moved
        browser.evaluate(f"{animator}.seek({instant}); new Promise(done => {frame}.requestAnimationFrame(() => "
                         f"{frame}.requestAnimationFrame(done)))")
        assert browser.evaluate(f"{animator}.actions[0].time") == pytest.approx(instant)
        boxes.append(walker_box(browser, frame, offset))
        shots.append(browser.screenshot().astype(int))
    assert shots[0].std() > 10  # not a blank canvas
    for shot, box in zip(shots, boxes):
        x0, y0, x1, y1 = box.astype(int)
        region = shot[max(y0, 0):y1, max(x0, 0):x1]
        orange = (region[:, :, 0] > 150) & (region[:, :, 0] - region[:, :, 2] > 80) & (region[:, :, 1] < 150)
        assert orange.sum() > 30  # the swing leg (its URDF colour: 0.85 0.35 0.2)
    changed = np.abs(shots[1] - shots[0]).sum(axis=2) > 30
    assert changed.sum() > 100
    allowed = np.zeros_like(changed)
    margin = 3  # px: antialiased edges
    for x0, y0, x1, y1 in (box.astype(int) for box in boxes):
        allowed[max(y0 - margin, 0):y1 + margin, max(x0 - margin, 0):x1 + margin] = True
    x0, y0, x1, y1 = gui_box(browser, frame, offset).astype(int)
    allowed[max(y0, 0):y1 + 1, max(x0, 0):x1 + 1] = True
    assert changed[~allowed].sum() == 0


def test_the_report_plays_the_walker_offline(browser, solved):
    browser.navigate((solved.folder / "report.html").resolve().as_uri())
    wait_for_scene(browser, REPORT_FRAME)
    browser.evaluate("document.getElementById('animation').scrollIntoView()")
    check_the_walker_renders_and_walks(browser, REPORT_FRAME,
                                       "document.getElementById('animation').getBoundingClientRect()",
                                       solved["period_s"])
    # The plots are there and decoded.
    sizes = browser.evaluate("Array.from(document.querySelectorAll('#plots img')).map(i => [i.id, i.complete, i.naturalWidth])")
    assert sorted(s[0] for s in sizes) == sorted(f"plot-{name}" for name in plots_for(solved))
    assert all(complete and width >= 700 for _, complete, width in sizes)
    # Nothing but the file itself and data: URLs was loaded.
    urls = browser.requested_urls()
    assert urls[0].startswith("file://") and all(u.startswith(("data:", "about:")) for u in urls[1:])


def test_a_live_meshcat_server_plays_the_walker(browser, solved):
    with st.views.live_view(solved) as live:
        browser.navigate(live.url)
        wait_for_scene(browser, "window")
        check_the_walker_renders_and_walks(browser, "window", "({x: 0, y: 0})", solved["period_s"])
        origin = live.url.split("/static/")[0].split("//")[1]  # 127.0.0.1:PORT
        for url in browser.requested_urls():
            assert url.startswith(("data:", f"http://{origin}/", f"ws://{origin}/")), url


def test_the_squat_report_draws_the_ground_and_the_contact_forces(browser, tmp_path):
    """`spacetime solve solo-squat` (a free-flyer held by four feet): its report's scene has the
    robot's visuals, a ground plank and one force arrow per foot, and playing it moves the arrows
    (their length follows the solved normal forces, which vary along the squat)."""
    folder = tmp_path / "solo"
    assert main(["solve", "solo-squat", "--quiet", "--out", str(folder)]) == 0
    browser.navigate((folder / "report.html").resolve().as_uri())
    wait_for_scene(browser, REPORT_FRAME)
    tree = f"{REPORT_FRAME}.viewer.scene_tree"
    assert browser.evaluate(f"{tree}.find(['meshcat', 'spacetime', 'ground']).object.children.length") == 1
    arrows = f"Object.keys({tree}.find(['meshcat', 'spacetime', 'forces']).children)"
    assert browser.evaluate(arrows) == ["00", "01", "02", "03"]
    length = (f"{tree}.find(['meshcat', 'spacetime', 'forces', '00', 'arrow']).object.scale.y")
    animator = f"{REPORT_FRAME}.viewer.animator"
    lengths = []
    for instant in (0.0, 0.5):  # standing, then the bottom of the squat (normal force largest)
        browser.evaluate(f"{animator}.pause(); {animator}.seek({instant})")
        lengths.append(browser.evaluate(length))
    assert 0 < lengths[0] < lengths[1]
