"""A standalone HTML page of a motion: meshcat's viewer script inlined and the scene's commands
embedded, so that it plays without a server or a network."""

from __future__ import annotations

import base64
import pathlib

from spacetime.views.motion import FPS, Motion
from spacetime.views.scene import draw


class _Recorder:
    """A meshcat 'window' that keeps the commands instead of sending them to a server."""

    def __init__(self):
        self.commands: list[bytes] = []

    def send(self, command) -> None:
        import umsgpack

        self.commands.append(umsgpack.packb(command.lower()))


def animation_html(results, model=None, *, steps: int | None = None, fps: float = FPS,
                   title: str = "spacetime") -> str:
    """A standalone HTML page playing the motion: no server, no network (the viewer script inlined)."""
    return animation_page(results, model, steps=steps, fps=fps, title=title)[0]


def animation_page(results, model=None, *, steps: int | None = None, fps: float = FPS,
                   title: str = "spacetime") -> tuple[str, Motion]:
    """`animation_html` and the `Motion` it plays."""
    from meshcat.visualizer import Visualizer

    recorder = _Recorder()
    played = draw(Visualizer(window=recorder), results, model, steps=steps, fps=fps)
    script = _viewer_script().replace("</script", "<\\/script")
    commands = "\n".join(f'run("{base64.b64encode(c).decode()}");' for c in recorder.commands)
    return f"""<!DOCTYPE html>
<html><head><meta charset="utf-8"><title>{_escape(title)}</title>
<style>body {{margin: 0;}} #meshcat-pane {{width: 100vw; height: 100vh; overflow: hidden;}}</style>
</head><body><div id="meshcat-pane"></div>
<script>{script}</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
function run(text) {{  // decoded here, in order: no fetch, not even of data: URLs
  var bytes = atob(text), buffer = new Uint8Array(bytes.length);
  for (var i = 0; i < bytes.length; i++) buffer[i] = bytes.charCodeAt(i);
  viewer.handle_command_bytearray(buffer);
}}
{commands}
viewer.gui.open();  // the animation controls in sight, the rest of meshcat's menu out of the way
for (var name of ["Scene", "Save / Load / Capture"]) viewer.gui.__folders[name].domElement.parentElement.style.display = "none";
</script></body></html>
""", played


def _viewer_script() -> str:
    """meshcat's viewer (three.js and its controls), one minified script of about 850 kB."""
    import meshcat

    return (pathlib.Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js").read_text(encoding="utf-8")


def _escape(text: str) -> str:
    return text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;").replace('"', "&quot;")
