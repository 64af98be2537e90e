"""A standalone HTML page of a motion: meshcat's viewer script inlined and the scene's commands
embedded, so that it plays without a server or a network.

Each mesh file's triangles are embedded once (`MESHES`: float32 positions and a uint16 or uint32
index, base64), however many visual elements draw it, and the commands that set those elements
refer to it by name; every other command is meshcat's own message (msgpack, base64), handed to
the viewer as its server would hand it. A JSON block (`<script id="spacetime-scene">`,
`scene_data(page)`) says what the scene holds: the force arrows' scale in N per m, the legend's
force, the friction cones, and per mesh file its triangles and how many elements draw it.
"""

from __future__ import annotations

import base64
import json
import pathlib
import re

import numpy as np

from spacetime.views.motion import FPS, Motion
from spacetime.views.scene import draw, legend_text, reference_force

SCENE_DATA = "spacetime-scene"  # id of the page's JSON block


class _Recorder:
    """A meshcat 'window' that keeps the commands instead of sending them to a server: each as the
    JavaScript statement that replays it, a mesh's triangles kept aside once per file."""

    def __init__(self):
        self.statements: list[str] = []
        self.meshes: dict[str, dict] = {}  # file -> {name, positions, index, index_type, triangles, uses}

    def send(self, command) -> None:
        import umsgpack

        geometry = getattr(getattr(command, "object", None), "geometry", None)
        key = getattr(geometry, "spacetime_mesh", None)
        if key is None:
            packed = base64.b64encode(umsgpack.packb(command.lower())).decode()
            self.statements.append(f'run("{packed}");')
            return
        entry = self.meshes.get(key)
        if entry is None:
            vertices = np.ascontiguousarray(geometry.vertices, dtype="<f4")
            small = len(vertices) < 2 ** 16
            faces = np.ascontiguousarray(geometry.faces, dtype="<u2" if small else "<u4")
            entry = self.meshes[key] = {
                "name": f"m{len(self.meshes)}", "positions": base64.b64encode(vertices.tobytes()).decode(),
                "index": base64.b64encode(faces.tobytes()).decode(),
                "index_type": "Uint16Array" if small else "Uint32Array", "triangles": len(faces), "uses": 0}
        entry["uses"] += 1
        lowered = command.lower()
        for item in lowered["object"]["geometries"]:
            if item.get("uuid") == geometry.uuid:
                item["data"] = {"spacetime_mesh": entry["name"]}
        self.statements.append(f"mesh({_json(lowered)});")


def _json(value) -> str:
    """JSON for a script element: numpy numbers as numbers, and no "</" that would end the script."""
    text = json.dumps(value, separators=(",", ":"), default=lambda o: o.item() if isinstance(o, np.generic) else
                      o.tolist() if isinstance(o, np.ndarray) else str(o))
    return text.replace("</", "<\\/")


def animation_html(results, model=None, *, steps: int | None = None, fps: float = FPS,
                   title: str = "spacetime", friction: dict | None = None) -> str:
    """A standalone HTML page playing the motion: no server, no network (the viewer script inlined).
    `friction` as `spacetime.views.scene.draw` takes it."""
    return animation_page(results, model, steps=steps, fps=fps, title=title, friction=friction)[0]


def animation_page(results, model=None, *, steps: int | None = None, fps: float = FPS,
                   title: str = "spacetime", friction: dict | None = None) -> tuple[str, Motion]:
    """`animation_html` and the `Motion` it plays."""
    from meshcat.visualizer import Visualizer

    recorder = _Recorder()
    played = draw(Visualizer(window=recorder), results, model, steps=steps, fps=fps, friction=friction)
    script = _viewer_script().replace("</script", "<\\/script")
    meshes = {entry["name"]: [entry["positions"], entry["index"], entry["index_type"]]
              for entry in recorder.meshes.values()}
    data = scene_summary(played, recorder.meshes)
    legend = _legend(data)
    commands = "\n".join(recorder.statements)
    return f"""<!DOCTYPE html>
<html><head><meta charset="utf-8"><title>{_escape(title)}</title>
<style>body {{margin: 0;}} #meshcat-pane {{width: 100vw; height: 100vh; overflow: hidden;}}
#legend {{position: absolute; left: 8px; bottom: 8px; font: 12px sans-serif; color: #222;
background: rgba(255, 255, 255, 0.8); padding: 4px 8px; border-radius: 4px;}}</style>
</head><body><div id="meshcat-pane"></div>{legend}
<script type="application/json" id="{SCENE_DATA}">{_json(data)}</script>
<script>{script}</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
function bytes(text) {{  // decoded here, in order: no fetch, not even of data: URLs
  var raw = atob(text), buffer = new Uint8Array(raw.length);
  for (var i = 0; i < raw.length; i++) buffer[i] = raw.charCodeAt(i);
  return buffer;
}}
function run(text) {{ viewer.handle_command_bytearray(bytes(text)); }}
var MESHES = {_json(meshes)}, decoded = {{}};
function mesh(command) {{  // a set_object whose geometry is a mesh file's triangles, embedded once
  for (var geometry of command.object.geometries) {{
    if (!geometry.data || !geometry.data.spacetime_mesh) continue;
    var name = geometry.data.spacetime_mesh, entry = MESHES[name];
    if (!decoded[name]) decoded[name] = [new Float32Array(bytes(entry[0]).buffer),
                                         new window[entry[2]](bytes(entry[1]).buffer)];
    geometry.data = {{attributes: {{position: {{itemSize: 3, type: "Float32Array", array: decoded[name][0],
                                               normalized: false}}}},
                     index: {{itemSize: 1, type: entry[2], array: decoded[name][1], normalized: false}}}};
  }}
  viewer.handle_command(command);
}}
{commands}
viewer.gui.open();  // the animation controls in sight, the rest of meshcat's menu out of the way
for (var name of ["Scene", "Save / Load / Capture"]) viewer.gui.__folders[name].domElement.parentElement.style.display = "none";
</script></body></html>
""", played


def scene_summary(played: Motion, meshes: dict[str, dict] | None = None) -> dict:
    """What the scene holds, for the page's JSON block: the visual elements drawn (and those whose
    mesh is missing), the mesh files, the force scale and legend, the friction cones."""
    elements = list(played.visuals)
    data = {
        "visuals": len(elements),
        "missing_meshes": [{"link": v.link, "file": v.missing} for v in elements if v.missing],
        "meshes": {key: {"triangles": entry["triangles"], "uses": entry["uses"]}
                   for key, entry in (meshes or {}).items()},
        "force_scale_N_per_m": played.force_scale,
        "reference_force_N": None, "friction": played.friction or {},
    }
    if played.force_scale is not None:
        largest = float(np.nanmax(np.linalg.norm(played.contact_forces, axis=2), initial=0.0))
        data["reference_force_N"] = reference_force(largest)
    return data


def _legend(data: dict) -> str:
    if data["force_scale_N_per_m"] is None:
        return ""
    scale, force = data["force_scale_N_per_m"], data["reference_force_N"]
    text = f"Contact forces: green arrows (grey: {legend_text(force, scale)})"
    if data["friction"]:
        text += f"; friction cones (blue): {friction_text(data['friction'])}"
    return f'<div id="legend">{_escape(text)}</div>'


def friction_text(friction: dict) -> str:
    """ "mu 0.8 (pyramid) at FL_FOOT, FR_FOOT": the cones drawn, frames of one coefficient together."""
    groups: dict[tuple, list[str]] = {}
    for frame, value in friction.items():
        groups.setdefault((value["mu"], value["model"]), []).append(frame)
    return "; ".join(f"mu {mu:g} ({model}) at {', '.join(frames)}" for (mu, model), frames in groups.items())


def scene_data(page: str) -> dict:
    """The JSON block of a page made by `animation_html` (see the module's docstring)."""
    match = re.search(rf'<script type="application/json" id="{SCENE_DATA}">(.*?)</script>', page, flags=re.S)
    if match is None:
        raise ValueError("not a page made by spacetime.views.animation_html: it has no scene data")
    return json.loads(match.group(1).replace("<\\/", "</"))


def _viewer_script() -> str:
    """meshcat's viewer (three.js and its controls), one minified script of about 850 kB."""
    import meshcat

    return (pathlib.Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js").read_text(encoding="utf-8")


def _escape(text: str) -> str:
    return text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;").replace('"', "&quot;")
