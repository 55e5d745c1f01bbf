"""Our camera render against POV-Ray 3.7 on one scene of eight primitives, and on one core vs two.

    .venv/bpy-5.2.3/bin/python scripts/bench_povray.py [--quick] [--width 1920 --height 1080]
        [--repeat 2] [--out docs/benchmarks]

The scene (``SCENE``): an infinite plane, a sphere, two tori, a cone, two cylinders and an
ellipsoid (a general quadric), one perspective camera and two point lights that cast shadows.
In one run the script

1. renders it with ``core.render`` at the requested size, the ``shaded`` pass (Lambert, two
   lights, shadow rays) and the ``index`` and ``depth`` passes, on one thread and on two
   worker processes (``Render(plan, threads=2, processes="spawn")``, the add-on's render), the
   shaded pass also on two threads and two forked processes, best of ``--repeat``; BLAS threads
   are pinned to one so that "one thread" means one core;
2. writes the same scene as a ``.pov`` file and times ``povray +W.. +H.. -D +WT1 -A +UA`` (one
   render thread, no antialiasing, alpha output) by wall clock, start-up and parsing included
   (what a user waits for);
3. renders the same file again with flat per-object colours (``+WT1 Declare=INDEX=1``, not
   timed) and compares POV-Ray's coverage (alpha) and object ids with our index pass pixel by
   pixel: it is the same scene only if they agree except on silhouette pixels.

Same camera rays: POV-Ray's perspective camera shoots, for pixel (i, j) of a W×H image, the
ray ``direction + ((i + ½)/W − ½)·right + (½ − (j + ½)/H)·up`` from ``location``
(``TracePixel::CreateCameraRay``, called at pixel centres); ours shoots through the pixel
centres of Blender's view plane. So ``right`` and ``up`` are the view plane's width and height
along the camera's axes and ``direction`` points at the plane's centre, at distance 1.

Same geometry: POV-Ray is left-handed with Y up; ours (Blender's) is right-handed with Z up.
Swapping Y and Z, P = [[1,0,0],[0,0,1],[0,1,0]], is a reflection that maps one convention onto
the other: every point, direction and light of our scene is written as P·x, and an object
placed by ``world_from_local`` M around its local primitive S is written as POV-Ray's own
primitive P(S) (a torus in XZ around Y, a cylinder along Y, the plane with normal y) under the
matrix P·M·P. Rays and surfaces are mapped by the same P, so every ray meets the same surface
at the same t.

Without ``povray`` on the PATH (``apt-get install povray``) the POV-Ray column is skipped with
a message; the two-core ratio is still measured. Writes ``scale_render.json`` into ``--out``.
The machine is shared: the one-vs-two-core ratio is only meaningful on a quiet machine, so the
load average is recorded before and after each timing and the timing repeated (up to
``--retries``) while the 1-minute load is above ``--max-load``.
"""

import os

# One thread means one core: pin BLAS/OpenMP pools before NumPy is imported (NumPy's small
# matrix products would otherwise use a second core behind our back).
for _name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_name, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import re  # noqa: E402
import resource  # noqa: E402
import shutil  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, REPO)

import core  # noqa: E402
from core.render import Camera, Light, Render, make_plan, workers  # noqa: E402
from harness.geometry import look_at  # noqa: E402
from harness.povray import (  # noqa: E402
    coverage,
    placed,
    pov_header,
    pov_matrix,
    pov_vector,
    run_povray,
)

#: (name, kind, parameters, world_from_local, albedo): the eight primitives.
SCENE = [
    ("floor", "plane", {}, placed((0.0, 0.0, -1.0)), (0.8, 0.8, 0.8)),
    ("sphere", "sphere", dict(radius=0.8), placed((-2.6, 0.4, -0.2)), (0.9, 0.3, 0.25)),
    (
        "torus",
        "torus",
        dict(major_radius=0.9, minor_radius=0.3),
        placed((0.0, 0.0, -0.4), ("x", 0.6)),
        (0.3, 0.65, 0.9),
    ),
    (
        "torus.001",
        "torus",
        dict(major_radius=0.55, minor_radius=0.18),
        placed((1.9, 2.2, -0.45), ("y", 0.9), ("z", 0.4)),
        (0.4, 0.8, 0.35),
    ),
    (
        "cone",
        "cone",
        dict(radius1=0.6, radius2=0.0, depth=1.4),
        placed((-1.2, 2.4, -0.3)),
        (0.95, 0.75, 0.2),
    ),
    (
        "cylinder",
        "cylinder",
        dict(radius=0.45, depth=1.6),
        placed((2.4, 0.6, -0.2)),
        (0.7, 0.4, 0.85),
    ),
    (
        "cylinder.001",
        "cylinder",
        dict(radius=0.25, depth=2.2),
        placed((-0.9, -1.9, -0.75), ("y", np.pi / 2), ("z", 0.5)),
        (0.2, 0.8, 0.75),
    ),
    (
        "ellipsoid",
        "ellipsoid",
        dict(semi_axes=(0.9, 0.5, 0.4)),
        placed((2.9, -1.4, -0.6), ("z", 0.7)),
        (0.95, 0.55, 0.7),
    ),
]

#: (name, location, watts): two point lights, both casting shadows.
LIGHTS = [("key", (3.0, -3.0, 4.0), 600.0), ("fill", (-4.0, -2.5, 5.0), 350.0)]

CAMERA_LOCATION = (0.0, -10.0, 2.2)
CAMERA_TARGET = (0.0, 0.0, -0.2)
CAMERA_LENS = 28.0
WORLD = (0.05, 0.05, 0.06)


def surface_of(kind, parameters):
    if kind == "plane":
        return core.Plane(size=None)
    if kind == "sphere":
        return core.Sphere(**parameters)
    if kind == "torus":
        return core.Torus(**parameters)
    if kind == "cone":
        return core.Cone(**parameters)
    if kind == "cylinder":
        return core.Cylinder(**parameters)
    if kind == "ellipsoid":
        return core.Quadric.from_kind("ELLIPSOID", parameters["semi_axes"], None)
    raise ValueError(f"kind must be a primitive of SCENE, got {kind!r}")


def build(width, height):
    """(scene, camera, lights, albedo) of ``SCENE`` in our core."""
    scene = core.Scene(
        [
            core.Instance(surface_of(kind, parameters), matrix, name)
            for name, kind, parameters, matrix, _ in SCENE
        ]
    )
    camera = Camera(
        matrix_world=look_at(CAMERA_LOCATION, CAMERA_TARGET),
        lens=CAMERA_LENS,
        resolution_x=width,
        resolution_y=height,
        clip_start=0.01,
        clip_end=1e9,
    )
    lights = [
        Light("POINT", watts, location=location, name=name) for name, location, watts in LIGHTS
    ]
    albedo = [colour for *_, colour in SCENE]
    return scene, camera, lights, albedo


# ------------------------------------------------------------------------------ POV-Ray file
def _pov_primitive(kind, parameters):
    """POV-Ray's primitive P(S) of our local primitive S (Z axis → Y axis)."""
    if kind == "plane":
        return "plane { y, 0"
    if kind == "sphere":
        return f"sphere {{ <0, 0, 0>, {parameters['radius']!r}"
    if kind == "torus":
        return f"torus {{ {parameters['major_radius']!r}, {parameters['minor_radius']!r}"
    if kind == "cone":
        half = 0.5 * parameters["depth"]
        return (
            f"cone {{ <0, {-half!r}, 0>, {parameters['radius1']!r}, <0, {half!r}, 0>, "
            f"{parameters['radius2']!r}"
        )
    if kind == "cylinder":
        half = 0.5 * parameters["depth"]
        return f"cylinder {{ <0, {-half!r}, 0>, <0, {half!r}, 0>, {parameters['radius']!r}"
    if kind == "ellipsoid":
        # POV-Ray's quadric A x² + B y² + C z² + ... + J = 0 of P(ellipsoid): the Y and Z
        # semi-axes swap (POV-Ray bounds an ellipsoid quadric itself).
        a, b, c = parameters["semi_axes"]
        return f"quadric {{ {pov_vector((1 / a**2, 1 / c**2, 1 / b**2))}, <0, 0, 0>, <0, 0, 0>, -1"
    raise ValueError(f"kind must be a primitive of SCENE, got {kind!r}")


def write_pov(path, camera):
    """Write ``SCENE`` as a POV-Ray 3.7 file: shaded, or flat object ids with ``INDEX=1``."""
    lines = pov_header(
        camera,
        LIGHTS,
        [
            "Written by scripts/bench_povray.py: the same scene, camera rays and lights as our",
            "render (Y and Z swapped: POV-Ray is left-handed, Y up).",
        ],
    )
    for index, (name, kind, parameters, matrix, albedo) in enumerate(SCENE):
        flat = (index + 1) / 16.0
        lines.append(
            f"{_pov_primitive(kind, parameters)} {pov_matrix(matrix)}\n"
            f"  #if (INDEX) pigment {{ rgb <{flat!r}, 0, 0> }} "
            f"finish {{ ambient 1 diffuse 0 }}\n"
            f"  #else pigment {{ rgb {pov_vector(albedo)} }} finish {{ ambient 0.05 diffuse 0.8 }}"
            f" #end\n}}  // {name}"
        )
    with open(path, "w") as handle:
        handle.write("\n".join(lines) + "\n")
    return path


# ------------------------------------------------------------------------------ measurements
def load():
    return os.getloadavg()[0]


def machine_busy():
    """(busy, total) CPU jiffies of the whole machine so far (/proc/stat), or None."""
    try:
        with open("/proc/stat") as handle:
            values = [int(v) for v in handle.readline().split()[1:]]
    except OSError:
        return None
    idle = values[3] + (values[4] if len(values) > 4 else 0)
    return sum(values) - idle, sum(values)


def others_cores(before, after, our_cpu, seconds):
    """Cores other processes kept busy during a timing: machine busy time minus ours."""
    if before is None or after is None or seconds <= 0:
        return None
    ticks = os.sysconf("SC_CLK_TCK")
    busy = (after[0] - before[0]) / ticks
    return max(0.0, (busy - our_cpu) / seconds)


def _page_faults():
    """Minor page faults of this process and its joined children so far."""
    return sum(
        resource.getrusage(who).ru_minflt
        for who in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN)
    )


def _workers_cpu():
    """(CPU seconds, of which system) of the shared spawned workers so far (/proc/PID/stat)."""
    total = system = 0.0
    tick = os.sysconf("SC_CLK_TCK")
    for pid in workers.shared_pool(0).pids:
        try:
            with open(f"/proc/{pid}/stat") as handle:
                fields = handle.read().rsplit(")", 1)[1].split()
        except OSError:
            continue
        user, kernel = int(fields[11]) / tick, int(fields[12]) / tick
        total += user + kernel
        system += kernel
    return total, system


def time_ours(scene, camera, lights, albedo, passes, threads, repeat, processes=False):
    """Best wall time of ``repeat`` renders (plan included) on ``threads`` threads/processes."""
    best = None
    for _ in range(repeat):
        before, busy = load(), machine_busy()
        children, faults = os.times(), _page_faults()
        workers_before = _workers_cpu() if processes == "spawn" else (0.0, 0.0)
        began, began_cpu = time.perf_counter(), time.process_time()
        plan = make_plan(scene, camera, passes, lights, WORLD, albedo)
        result = Render(plan, threads=threads, processes=processes).run()
        seconds, cpu = time.perf_counter() - began, time.process_time() - began_cpu
        done = os.times()
        # Spawned workers outlive the render (they are never joined): their CPU time is read
        # from /proc instead.
        workers_after = _workers_cpu() if processes == "spawn" else (0.0, 0.0)
        cpu += workers_after[0] - workers_before[0]
        # Forked workers' CPU time reaches os.times() once they are joined.
        cpu += (
            done.children_user
            - children.children_user
            + done.children_system
            - children.children_system
        )
        system = done.system - children.system + done.children_system - children.children_system
        system += workers_after[1] - workers_before[1]
        row = dict(
            passes=",".join(passes),
            threads=threads,
            processes=processes,
            seconds=seconds,
            cpu_seconds=cpu,
            system_seconds=system,
            page_faults=_page_faults() - faults,
            cores_used=cpu / seconds,
            others_cores=others_cores(busy, machine_busy(), cpu, seconds),
            load_before=before,
            load_after=load(),
            stats=result.stats,
        )
        if best is None or seconds < best[0]["seconds"]:
            best = (row, result)
    return best


def time_thread_pair(scene, camera, lights, albedo, passes, repeat, max_load, retries, povray=None):
    """1 thread, 2 threads and 2 forked processes, interleaved, until each has been timed
    while other processes kept at most ``max_load`` cores busy (at least ``repeat`` rounds, at
    most ``retries``); ``povray()`` (returning its wall seconds), where given, is timed in every
    round too, so that both renderers get the same number of tries under the same load.

    The machine is shared and quiet only in short spells: each configuration's best (fastest)
    run is the one least disturbed, and the ratios compare those bests. Returns the three best
    rows, every round, a summary of the bests, and POV-Ray's timings (one per round).
    """
    attempts, best, povray_times = [], {}, []
    for attempt in range(max(retries, repeat)):
        if povray is not None:
            before, busy = load(), machine_busy()
            seconds = povray()
            # POV-Ray runs in a child process: its CPU time counts as "others" here, so the
            # others' cores are those beyond POV-Ray's one.
            others = others_cores(busy, machine_busy(), 0.0, seconds)
            povray_times.append(
                dict(
                    seconds=seconds,
                    load_before=before,
                    load_after=load(),
                    others_cores=None if others is None else max(0.0, others - 1.0),
                )
            )
        runs = {}
        for name, threads, processes in (
            ("one", 1, False),
            ("spawned", 2, "spawn"),
            ("two", 2, False),
            ("forked", 2, True),
        ):
            row, _ = time_ours(scene, camera, lights, albedo, passes, threads, 1, processes)
            runs[name] = row
            if name not in best or row["seconds"] < best[name]["seconds"]:
                best[name] = row
        others = [row["others_cores"] for row in runs.values()]
        attempts.append(
            dict(
                one=runs["one"]["seconds"],
                spawned=runs["spawned"]["seconds"],
                two=runs["two"]["seconds"],
                forked=runs["forked"]["seconds"],
                spawn_ratio=runs["one"]["seconds"] / runs["spawned"]["seconds"],
                ratio=runs["one"]["seconds"] / runs["two"]["seconds"],
                process_ratio=runs["one"]["seconds"] / runs["forked"]["seconds"],
                worst_load=max(max(r["load_before"], r["load_after"]) for r in runs.values()),
                others_cores=None if None in others else max(others),
            )
        )
        print(
            f"[bench] {','.join(passes)} round {attempt + 1}: 1 thread "
            f"{attempts[-1]['one']:.2f} s, 2 worker processes {attempts[-1]['spawned']:.2f} s, "
            f"2 threads {attempts[-1]['two']:.2f} s, 2 forked processes "
            f"{attempts[-1]['forked']:.2f} s; other processes ≤ "
            f"{_cores(attempts[-1]['others_cores'])} cores",
            flush=True,
        )
        quiet = all(
            row["others_cores"] is not None and row["others_cores"] <= max_load
            for row in best.values()
        )
        if quiet and attempt + 1 >= repeat:
            break
    others = [row["others_cores"] for row in best.values()]
    summary = dict(
        one=best["one"]["seconds"],
        spawned=best["spawned"]["seconds"],
        two=best["two"]["seconds"],
        forked=best["forked"]["seconds"],
        spawn_ratio=best["one"]["seconds"] / best["spawned"]["seconds"],
        ratio=best["one"]["seconds"] / best["two"]["seconds"],
        process_ratio=best["one"]["seconds"] / best["forked"]["seconds"],
        worst_load=max(max(r["load_before"], r["load_after"]) for r in best.values()),
        others_cores=None if None in others else max(others),
    )
    return (
        (best["one"], best["spawned"], best["two"], best["forked"]),
        attempts,
        summary,
        povray_times,
    )


def time_ticks(scene, camera, lights, albedo, passes, threads, interval=0.02):
    """A UI timer's view of the render: ``advance(0)`` every ``interval`` s until done.

    Returns the durations of the ticks (what a modal operator's tick blocks the interface
    for), the tile time for comparison, and the wall time of the whole render.
    """
    plan = make_plan(scene, camera, passes, lights, WORLD, albedo)
    job = Render(plan, threads=threads, processes="spawn")
    ticks, began = [], time.perf_counter()
    while not job.done:
        tick = time.perf_counter()
        job.advance(timeout=0.0)
        ticks.append(time.perf_counter() - tick)
        time.sleep(interval)
    seconds = time.perf_counter() - began
    return dict(
        ticks=len(ticks),
        tick_max=max(ticks),
        tick_mean=float(np.mean(ticks)),
        tile_mean=job.stats["seconds_tiles"] / len(job.tiles),
        seconds=seconds,
        threads=threads,
    )


def main(argv):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="480×270, one repeat, one retry")
    parser.add_argument("--width", type=int, default=1920)
    parser.add_argument("--height", type=int, default=1080)
    parser.add_argument("--repeat", type=int, default=2, help="best of N for each timing")
    parser.add_argument(
        "--retries",
        type=int,
        default=8,
        help="most interleaved rounds of the thread ratio while the machine is loaded",
    )
    parser.add_argument(
        "--max-load",
        type=float,
        default=0.3,
        help="cores kept busy by other processes (from /proc/stat; the 1-minute "
        "load average where unavailable) above which the thread ratio is "
        "measured again",
    )
    parser.add_argument("--povray", default=shutil.which("povray"))
    parser.add_argument("--out", default=os.path.join(REPO, "docs", "benchmarks"))
    args = parser.parse_args(argv)
    if args.quick:
        args.width, args.height, args.repeat, args.retries = 480, 270, 1, 1
    # The command as run (the output folder aside).
    shown, skip = [], False
    for word in argv:
        if skip:
            skip = False
        elif word == "--out":
            skip = True
        elif not word.startswith("--out="):
            shown.append(word)
    command = " ".join([".venv/bpy-5.2.3/bin/python scripts/bench_povray.py", *shown])
    scene, camera, lights, albedo = build(args.width, args.height)
    rows, start_load = [], load()

    # POV-Ray's file first: it is timed in the same rounds as ours.
    povray, pov_path, last = None, None, {}
    if args.povray and os.path.exists(args.povray):
        folder = tempfile.mkdtemp(prefix="bench-povray-")
        pov_path = write_pov(os.path.join(folder, "scene.pov"), camera)

        def povray_run():
            seconds, last["image"], last["log"] = run_povray(
                args.povray, pov_path, args.width, args.height
            )
            return seconds
    else:
        povray_run = None
        print(
            "[bench] povray is not installed (apt-get install povray): the POV-Ray column is "
            "skipped",
            flush=True,
        )

    # 1. Ours: shaded on one thread, two worker processes (the add-on's render), two threads
    #    and two forked processes, index and depth alike; POV-Ray on one thread in the same
    #    rounds. The workers start once, before any timing (as the add-on's first render
    #    starts them and later ones reuse them); their start-up is reported apart.
    worker_start = workers.shared_pool(2).start_seconds
    shaded_rows, attempts, thread_best, povray_times = time_thread_pair(
        scene,
        camera,
        lights,
        albedo,
        ["shaded"],
        args.repeat,
        args.max_load,
        args.retries,
        povray_run,
    )
    rows += list(shaded_rows)
    for passes in (["index"], ["depth"]):
        for threads in (1, 2):
            row, result = time_ours(
                scene,
                camera,
                lights,
                albedo,
                passes,
                threads,
                args.repeat,
                "spawn" if threads > 1 else False,
            )
            rows.append(row)
            print(f"[bench] {passes[0]} {threads} worker(s): {row['seconds']:.2f} s", flush=True)
            if passes == ["index"]:
                index_image = result.passes["index"]
    ticks = time_ticks(scene, camera, lights, albedo, ["shaded"], 2)
    ticks["worker_start_seconds"] = worker_start
    print(
        f"[bench] modal ticks: {ticks['ticks']} ticks, longest {ticks['tick_max'] * 1e3:.1f} ms",
        flush=True,
    )

    # 2. POV-Ray: its fastest round, and the same scene (coverage and object ids).
    if povray_run is not None:
        version = (
            subprocess.run([args.povray, "--version"], capture_output=True, text=True)
            .stderr.strip()
            .splitlines()
        )
        best = min(povray_times, key=lambda row: row["seconds"])
        shaded_image, log = last["image"], last["log"]
        _, index_pov, _ = run_povray(args.povray, pov_path, args.width, args.height, index=True)
        shadow_tests = re.search(r"Shadow Ray Tests:\s+(\d+)", log)
        own = dict(
            re.findall(
                r"^\s*(Parse|Bounding|Photon|Radiosity|Trace|Elapsed) Time:?\s+"
                r".*?(\d+\.\d+) seconds",
                log,
                re.MULTILINE,
            )
        )
        with open(pov_path) as handle:
            pov_text = handle.read()
        povray = dict(
            binary=args.povray,
            version=next((v for v in version if "POV-Ray" in v), ""),
            seconds=best["seconds"],
            load_before=best["load_before"],
            load_after=best["load_after"],
            others_cores=best["others_cores"],
            rounds=[row["seconds"] for row in povray_times],
            reported=own,
            shadow_ray_tests=int(shadow_tests.group(1)) if shadow_tests else None,
            comparison=coverage(index_image, shaded_image, index_pov),
            pov_file=pov_text,
        )
        print(
            f"[bench] povray +WT1: {best['seconds']:.2f} s (fastest of {len(povray_times)}); "
            f"coverage {povray['comparison']}",
            flush=True,
        )

    report = make_report(args, command, rows, attempts, thread_best, povray, start_load, ticks)
    os.makedirs(args.out, exist_ok=True)
    with open(os.path.join(args.out, "scale_render.json"), "w") as handle:
        json.dump(report, handle, indent=1)
    print(report["markdown"])
    return 0


def _cores(value):
    return "?" if value is None else f"{value:.2f}"


def make_report(args, command, rows, attempts, best, povray, start_load, ticks):
    def row_of(passes, threads):
        return next(
            r
            for r in rows
            if r["passes"] == passes and r["threads"] == threads and not r["processes"]
        )

    shaded_one = row_of("shaded", 1)
    best_attempt = best
    thread_ratio = best_attempt["ratio"]
    process_ratio = best_attempt["process_ratio"]
    targets = []
    size = f"{args.width}×{args.height}"
    if povray is not None:
        ratio = shaded_one["seconds"] / povray["seconds"]
        targets.append(
            dict(
                name=f"shaded {size}, 1 thread: ours / POV-Ray 3.7 +WT1",
                ratio=ratio,
                goal=1.0,
                better="lower",
                met=bool(ratio <= 1.0),
                note=(
                    f"ours {shaded_one['seconds']:.2f} s (two point lights, shadow rays), POV-Ray "
                    f"{povray['seconds']:.2f} s wall (start-up and parse included), each the "
                    f"fastest of {len(povray['rounds'])} interleaved rounds; coverage "
                    f"mismatch {povray['comparison']['coverage_mismatch']} of "
                    f"{povray['comparison']['pixels']} pixels"
                ),
            )
        )
    # The two-core ratio is taken per round (the round's 1-thread run and the worker-process
    # run after it share the machine's speed of the moment) and the median round counts, as
    # scripts/bench_kernels.py does: on this virtual machine the same 1-thread render varied
    # 1.2–2.6 s within minutes with no other process busy, so the fastest runs of different
    # rounds compare different moments.
    round_ratios = sorted(a["spawn_ratio"] for a in attempts)
    spawn_ratio = float(np.median(round_ratios))
    fastest_ratio = best_attempt["spawn_ratio"]
    targets.append(
        dict(
            name=f"shaded {size}: 1 thread / 2 worker processes (the add-on's render)",
            ratio=spawn_ratio,
            goal=1.7,
            better="higher",
            met=bool(spawn_ratio >= 1.7),
            note=(
                f"median of the {len(attempts)} interleaved rounds' ratios "
                f"({', '.join(f'{r:.2f}' for r in round_ratios)}); fastest against fastest "
                f"{best_attempt['one']:.2f} s / {best_attempt['spawned']:.2f} s = "
                f"{fastest_ratio:.2f}× at 1-minute load "
                f"≤ {best_attempt['worst_load']:.2f}, other processes using ≤ "
                f"{_cores(best_attempt['others_cores'])} cores; Render(processes='spawn'), as the "
                f"add-on's engine runs it, workers started once before ("
                f"{ticks['worker_start_seconds']:.2f} s). For comparison, 2 threads "
                f"{best_attempt['two']:.2f} s ({thread_ratio:.2f}×: one GIL) and 2 forked "
                f"processes {best_attempt['forked']:.2f} s ({process_ratio:.2f}×, scripts only)"
            ),
        )
    )

    lines = [
        "## Camera render: POV-Ray 3.7 and two cores",
        "",
        f"`{command}` on {platform.machine()}, {os.cpu_count()} CPU cores, Python "
        f"{platform.python_version()}, NumPy {np.__version__}; 1-minute load {start_load:.2f} at "
        f"the start. Scene: an infinite plane, a sphere, two tori, a cone, two cylinders and an "
        f"ellipsoid (quadric), two point lights with shadows, one perspective camera, {size}, "
        "one ray per pixel. Times are wall seconds, best of "
        f"{args.repeat}, the plan included; BLAS pinned to one thread.",
        "",
        "| renderer | pass | threads | seconds | CPU seconds (system) | page faults | cores used | "
        "others' cores | camera rays | shadow rays | load before/after |",
        "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | --- |",
    ]
    for row in rows:
        stats = row["stats"]
        workers = (
            f"{row['threads']}"
            + {
                "spawn": " worker processes",
                True: " forked processes",
                False: " threads" if row["threads"] > 1 else "",
            }[row["processes"]]
        )
        lines.append(
            f"| ours | {row['passes']} | {workers} | {row['seconds']:.2f} | "
            f"{row['cpu_seconds']:.2f} ({row['system_seconds']:.2f}) | "
            f"{row['page_faults']:,} | {row['cores_used']:.2f} | "
            f"{_cores(row['others_cores'])} | {stats['camera_rays']:,} | "
            f"{stats['shadow_rays']:,} | {row['load_before']:.2f}/"
            f"{row['load_after']:.2f} |"
        )
    if povray is not None:
        lines.append(
            f"| POV-Ray ({povray['version']}) | shaded | 1 | {povray['seconds']:.2f} | "
            f"– | – | – | {_cores(povray['others_cores'])} | – | "
            f"{povray['shadow_ray_tests'] or 0:,} | "
            f"{povray['load_before']:.2f}/{povray['load_after']:.2f} |"
        )
    lines += ["", "| target | ratio | goal | met |", "| --- | ---: | ---: | --- |"]
    for target in targets:
        lines.append(
            f"| {target['name']} | {target['ratio']:.2f} | "
            f"{'≤' if target['better'] == 'lower' else '≥'} {target['goal']} | "
            f"{'yes' if target['met'] else 'no'} |"
        )
    lines.append("")
    if povray is not None:
        c = povray["comparison"]
        lines.append(
            f"Same scene: POV-Ray's alpha covers {c['covered_povray']:,} pixels, our index pass "
            f"{c['covered_ours']:,}; they differ on {c['coverage_mismatch']} pixels, and POV-Ray's "
            f"flat object ids (a second, untimed render) differ from our index on "
            f"{c['id_mismatch']} pixels ({c['id_mismatch_off_silhouette']} off silhouettes). "
            "POV-Ray's own timers: "
            + ", ".join(f"{k} {v} s" for k, v in povray["reported"].items())
            + f"; its shadow ray tests: {povray['shadow_ray_tests']:,} (ours "
            f"{shaded_one['stats']['shadow_rays']:,})."
        )
    else:
        lines.append("POV-Ray was not installed (`apt-get install povray`): its column is skipped.")
    lines.append("")
    lines.append(
        "Rounds (1 thread s / 2 worker processes s / 2 threads s / 2 forked processes s; "
        "worst 1-minute load, most cores other processes used); the shaded rows above are each "
        "configuration's fastest run: "
        + "; ".join(
            f"{a['one']:.2f}/{a['spawned']:.2f}/{a['two']:.2f}/{a['forked']:.2f} = "
            f"{a['spawn_ratio']:.2f}×/{a['ratio']:.2f}×/{a['process_ratio']:.2f}× at "
            f"{a['worst_load']:.2f}, {_cores(a['others_cores'])}"
            for a in attempts
        )
        + '. "Cores used" is our CPU time (threads, forked workers, and the spawned workers\' '
        "from /proc) over wall time; \"others' cores\" the machine's busy time (/proc/stat) "
        "less ours over "
        "wall time; page faults are minor faults (getrusage) of this process and its "
        "joined workers."
    )
    lines.append(
        f"UI responsiveness (what the add-on's modal operator does): the shaded render on 2 "
        f"worker processes driven by `Render.advance(0)` every 20 ms took {ticks['ticks']} "
        "ticks; the "
        f"longest tick blocked for {ticks['tick_max'] * 1e3:.1f} ms (mean "
        f"{ticks['tick_mean'] * 1e3:.2f} ms) while a tile took {ticks['tile_mean'] * 1e3:.0f} ms "
        "on its worker."
    )
    stats = shaded_one["stats"]
    lines.append(
        f"Where the 1-thread shaded time goes (thread seconds): camera rays "
        f"{stats['seconds_camera']:.2f} s ({stats['instance_tests']:,} instance tests, "
        f"{stats['node_tests']:,} BVH box tests), shading and shadow rays "
        f"{stats['seconds_shading']:.2f} s."
    )
    for attempt in attempts:
        attempt.pop("rows", None)
    return dict(
        title="Camera render against POV-Ray 3.7, and on two cores",
        command=command,
        targets=targets,
        markdown="\n".join(lines),
        rows=rows,
        attempts=attempts,
        povray=povray,
        size=[args.width, args.height],
        ticks=ticks,
    )


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
