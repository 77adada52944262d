"""A self-contained page of a meshcat scene: the viewer's JavaScript (three.js inside, from the meshcat package)
inlined, then every scene command as a msgpack blob in base64, replayed when the page loads. It opens from disk
with no network and no server (meshcat's own static export needs its ZMQ server running).

The page sets ``document.title`` to ``"<title> | meshes=<n> | console_errors=<e>"`` once the scene is built (n: the
three.js meshes in the scene graph; e: its ``console.error`` calls and uncaught errors so far), so that a test in
a headless browser can tell a drawn scene from an empty or broken one.
"""

from __future__ import annotations

import base64
import json
from pathlib import Path

ERROR_COUNTER = """window.blinkErrors = 0;
(function () { const error = console.error;
  console.error = function () { window.blinkErrors += 1; return error.apply(console, arguments); };
  window.addEventListener("error", function () { window.blinkErrors += 1; }); })();"""
"""Counts the page's ``console.error`` calls and uncaught errors into ``window.blinkErrors`` (shown in the title)."""

PAGE = """<!DOCTYPE html>
<html>
<head><meta charset="utf-8"><title>{title}</title>
<style>body {{ margin: 0; }} #meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
#caption {{ position: absolute; left: 8px; bottom: 8px; font: 13px sans-serif; color: #222;
  background: rgba(255,255,255,0.8); padding: 4px 6px; max-width: 60vw; white-space: pre-line; }}</style>
</head>
<body>
<div id="meshcat-pane"></div>
<div id="caption">{caption}</div>
<script>{error_counter}</script>
<script>{viewer_js}</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
var commands = [{commands}];
for (var i = 0; i < commands.length; i++) {{
  var raw = atob(commands[i]);
  var bytes = new Uint8Array(raw.length);
  for (var j = 0; j < raw.length; j++) bytes[j] = raw.charCodeAt(j);
  viewer.handle_command_bytearray(bytes);
}}
var meshes = 0;
viewer.scene.traverse(function (o) {{ if (o.isMesh) meshes += 1; }});
document.title = {title_js} + " | meshes=" + meshes + " | console_errors=" + window.blinkErrors;
</script>
</body>
</html>
"""


def viewer_javascript() -> str:
    """The meshcat viewer bundle shipped with the meshcat package (``viewer/dist/main.min.js``)."""
    import meshcat

    path = Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js"
    return path.read_text(encoding="utf-8")


def write_page(path: str | Path, commands: list[dict], *, title: str, caption: str = "") -> Path:
    """Write the page of the lowered meshcat ``commands`` (dicts of ``meshcat.commands.*.lower()``) to ``path``
    (its folder made if needed; ``ValueError`` in one line if it cannot be written)."""
    import umsgpack

    blobs = ",".join(f'"{base64.b64encode(umsgpack.packb(c)).decode("ascii")}"' for c in commands)
    html = PAGE.format(title=_escape(title), title_js=json.dumps(title), caption=_escape(caption),
                       viewer_js=viewer_javascript(), commands=blobs, error_counter=ERROR_COUNTER)
    return write_text(path, html)


def write_text(path: str | Path, text: str) -> Path:
    """Write a page atomically (a temporary file renamed into place), its folder made if needed; ``ValueError`` in
    one line if it cannot be written."""
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f".{path.name}.tmp")
        tmp.write_text(text, encoding="utf-8")
        tmp.replace(path)
    except OSError as exc:
        raise ValueError(f"{path}: cannot write the page ({exc.strerror or exc})") from None
    return path


def _escape(text: str) -> str:
    return text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;").replace('"', "&quot;")
