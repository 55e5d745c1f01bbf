"""Checks the frames of the render-farm command line that tests/gui/run.sh runs on the scene the
window session saved (an analytic torus whose Minor Radius is keyed 0.35 at frame 1 and 0.6 at
frame 3, transparent film, RGBA PNG):

    blender -b scene.blend -E ANALYTIC -o //out/frame_#### -s 1 -e 3 -a

Run as ``blender -b --factory-startup --python check_frames.py -- FOLDER RESULT.json SESSION.json``:
FOLDER must hold exactly frame_0001.png, frame_0002.png and frame_0003.png, of the same size,
pairwise different, whose coverage (pixels with alpha > 0) grows strictly with the keyed radius;
frame 3's size and coverage must be those of the window session's F12 render of frame 3 (its
``checks.f12`` in SESSION.json: the same scene, frame and engine). Writes RESULT.json; exits 1
when a check fails.
"""

import json
import os
import sys

import bpy
import numpy as np

folder, result_path, session_path = sys.argv[sys.argv.index("--") + 1 :][:3]
names = sorted(os.listdir(folder)) if os.path.isdir(folder) else []
result = {"files": names, "frames": {}}
problems = []
if names != ["frame_0001.png", "frame_0002.png", "frame_0003.png"]:
    problems.append(f"expected frame_0001..0003.png in {folder}, found {names}")
contents = {}
for name in names:
    path = os.path.join(folder, name)
    with open(path, "rb") as handle:
        contents[name] = handle.read()
    image = bpy.data.images.load(path)
    width, height = image.size
    alpha = np.array(image.pixels[:], dtype=np.float32).reshape(height, width, 4)[..., 3]
    bpy.data.images.remove(image)
    result["frames"][name] = {
        "size": [width, height],
        "bytes": len(contents[name]),
        "covered_pixels": int((alpha > 0).sum()),
    }
frames = [result["frames"][n] for n in names]
if len({tuple(f["size"]) for f in frames}) > 1:
    problems.append("the frames differ in size")
if len(set(contents.values())) != len(contents):
    problems.append("two frames are byte-identical")
covered = [f["covered_pixels"] for f in frames]
if len(covered) == 3 and not 0 < covered[0] < covered[1] < covered[2]:
    problems.append(f"coverage does not grow with the keyed minor radius: {covered}")
with open(session_path) as handle:
    f12 = json.load(handle)["checks"].get("f12", {})
result["f12"] = {k: f12.get(k) for k in ("frame", "saved_size", "covered_pixels")}
last = result["frames"].get("frame_0003.png")
if (
    last is None
    or f12.get("frame") != 3
    or last["size"] != f12.get("saved_size")
    or last["covered_pixels"] != f12.get("covered_pixels")
):
    problems.append(
        f"frame 3 of the command line ({last}) is not the window's F12 render of "
        f"frame 3 ({result['f12']})"
    )
result["passed"] = not problems
result["problems"] = problems
with open(result_path, "w") as handle:
    json.dump(result, handle, indent=1)
print(f"[farm] covered pixels {covered}; {problems if problems else 'passed'}", flush=True)
sys.stdout.flush()
os._exit(0 if not problems else 1)
