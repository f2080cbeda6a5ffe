"""``planner animate --html``: one self-contained HTML file that plays a plan in 3D.

The viewer is planner's own (``viewer.js`` beside this module, ~300 lines of plain WebGL2), not
a library. Why: the scene is already triangles by the time it leaves Python (Pinocchio's mesh
loader reads STL/DAE/OBJ, ``planner.io.scene`` tessellates primitives and places everything by
frame name), so the page only has to draw indexed triangles with a flat-shading shader, move
them by sampled frame poses and offer a slider; that needs no scene graph and no file loaders.
The alternatives cost more than they bring: meshcat (the Pinocchio ecosystem's viewer) has had
no PyPI release since 2021 and pulls in ipython, pyzmq, tornado and pyngrok, and its static
page needs its ZMQ server running; k3d needs ipywidgets/anywidget and ships 8 MB; plotly's 3D
meshes cannot move rigidly (every frame re-sends every vertex). Here nothing is added to the
dependencies, the page is the scene's data plus ~15 kB of script, and nothing is fetched when it
is viewed (no URL in the page).
"""

from __future__ import annotations

import base64
import json
from importlib import resources
from pathlib import Path

import numpy as np

from planner.interrupts import write_text
from planner.io.scene import Scene

_PAGE = """<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>{title}</title>
<style>
  html, body {{ margin: 0; height: 100%; overflow: hidden; font: 13px sans-serif; }}
  #view {{ position: absolute; top: 0; left: 0; width: 100%; height: calc(100% - 40px); }}
  #title {{ position: absolute; top: 8px; left: 10px; color: #333; pointer-events: none; }}
  #message {{ position: absolute; top: 30px; left: 10px; color: #b00; }}
  #bar {{ position: absolute; bottom: 0; left: 0; right: 0; height: 40px; display: flex;
         align-items: center; gap: 10px; padding: 0 10px; background: #f2f2f2; }}
  #time {{ flex: 1; }}
  #play {{ width: 60px; }}
</style>
</head>
<body>
<canvas id="view"></canvas>
<div id="title"></div><div id="message"></div>
<div id="bar"><button id="play">pause</button><input id="time" type="range" min="0" value="0">
<span id="clock"></span></div>
<script type="application/json" id="planner-scene">{scene}</script>
<script>
{script}
</script>
</body>
</html>
"""


def _b64(values, dtype) -> str:
    return base64.b64encode(np.ascontiguousarray(values, dtype=dtype).tobytes()).decode("ascii")


def _pose12(matrix: np.ndarray) -> np.ndarray:
    """The column-major 3x4 [R | t] of 4x4 matrices (last axes)."""
    return np.concatenate([np.swapaxes(matrix[..., :3, :3], -1, -2).reshape(*matrix.shape[:-2], 9),
                           matrix[..., :3, 3]], axis=-1)


def scene_json(scene: Scene) -> dict:
    """The scene as the page reads it (arrays as base64 of little-endian float32 / uint32)."""
    center, radius = scene.bounds()
    return {
        "title": scene.title, "duration": float(scene.times[-1]),
        "times": [float(t) for t in scene.times], "frames": scene.frames,
        "poses": _b64(_pose12(scene.poses), "<f4"), "trace": _b64(scene.trace, "<f4"),
        "meshes": [{"vertices": _b64(m.vertices, "<f4"), "triangles": _b64(m.triangles, "<u4"),
                    "count": len(m.triangles)} for m in scene.meshes],
        "items": [{"kind": it.kind, "name": it.name, "frame": it.frame, "mesh": it.mesh,
                   "local": [float(v) for v in _pose12(it.local)],
                   "color": [float(c) for c in it.color]} for it in scene.items],
        "center": [float(c) for c in center], "radius": radius, "planar": scene.is_planar(),
    }


def viewer_script() -> str:
    return resources.files("planner.io").joinpath("viewer.js").read_text(encoding="utf-8")


def write_html(scene: Scene, out: str | Path) -> Path:
    """Write the page (atomically); it embeds the viewer script and all the scene's data."""
    data = json.dumps(scene_json(scene), separators=(",", ":")).replace("</", "<\\/")
    title = scene.title.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
    return write_text(Path(out), _PAGE.format(title=title, scene=data, script=viewer_script()))
