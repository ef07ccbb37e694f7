"""``flight-diagrams playback``: a mission's flight as a self-contained 3-D page from Drake's Meshcat.

::

    flight-diagrams playback VEHICLE/MISSION [--duration S] [--trace TRACE.csv] [--out FILE.html]
                             [--fps N] [--vehicle-scale S]

``VEHICLE/MISSION`` names a shipped mission (``rdd2/truth``, ``cubs2/pattern``; a bare mission
name works when exactly one vehicle has it), or is the path of a mission file of your own
(``*.toml``, validated as the shipped ones are). Without ``--trace`` the mission is flown (its first
``--duration`` seconds when given) through :func:`diagrams.flight.fly`; with ``--trace`` the trace.csv that ``qualify`` wrote is replayed, no
simulator needed (``--duration`` then cuts the replay). The page goes to ``--out`` (default
``artifacts/playback/<vehicle>/<mission>.html``), written atomically; bad input (unknown mission,
malformed trace, bad option) is one line on stderr, exit 2, and no file.

The scene (Drake's z-up world = the missions' ENU frame), by Meshcat path:

* ``/flight/ground``: a ground plane under the flown area (top face at z = 0), ``/flight/ground_grid``
  its grid lines (1-2-5 m spacing; Meshcat's own ``/Grid`` and ``/Axes`` are hidden);
* ``/flight/waypoints/wpNN``: the mission's waypoints (spheres);
* ``/flight/reference``: the reference trajectory: RDD2's ``reference.position_world`` as
  flown, CUBS2's waypoint route (the outer loop's straight legs); RDD2 also animates
  ``/flight/reference_marker``, the reference point at each frame;
* ``/flight/planned_path``: the path the vehicle's outer loop plans for the mission, when its
  registry entry has a ``planned_path`` (CUBS2's Dubins-polynomial path, green);
* ``/flight/trail/segNNN``: the flown trail, in pieces that appear as the vehicle passes them;
* ``/flight/vehicle``: the vehicle, posed at each frame from the trace's position and attitude
  quaternion (``plant.state.position_world.*``, ``plant.state.attitude.w/x/y/z``, body FLU to
  world); ``/flight/vehicle/model`` holds its geometry (RDD2 a Quad-X with four rotors, the
  front pair orange; CUBS2 a high-wing monoplane), drawn ``--vehicle-scale`` times its size
  (default: true size, enlarged only as needed to be at least 1/20 of the flown area; the page's
  caption says the factor);
* ``/flight/wind``: for a trace with wind (``wind.wind_world.wind_world.x/y/z``), an arrow above the
  vehicle along the ENU wind at each frame, its length proportional to the wind speed (the strongest
  wind drawn at 15 % of the flown area's extent).

Frames are the trace decimated to ``--fps`` (default 30) frames per simulated second; Meshcat's
"Animations" controls (play, pause, reset, time slider) are the timeline. The HTML embeds
Meshcat's viewer (about 2.2 MB): it needs no network to render.
"""

from __future__ import annotations

import csv
import html
import logging
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from diagrams import flight as flights
from vehicles import missions, registry
from vehicles.templates.visuals import rgba

from . import artifacts
from .traces import Trace

POSITION = tuple(f"plant.state.position_world.{a}" for a in "xyz")
ATTITUDE = tuple(f"plant.state.attitude.{a}" for a in "wxyz")
REFERENCE = tuple(f"reference.position_world.{a}" for a in "xyz")
DEFAULT_FPS = 30.0
TRAIL_SEGMENTS = 100
"""At most this many trail pieces (each appears when the vehicle reaches its end)."""
VISIBLE_FRACTION = 1.0 / 20.0
"""The automatic vehicle scale draws the vehicle at least this fraction of the flown area's extent."""
ROOT = "/flight"
PATHS = {name: f"{ROOT}/{name}" for name in ("ground", "waypoints", "reference", "reference_marker", "planned_path",
                                              "trail", "vehicle", "wind")}
WIND = tuple(f"wind.wind_world.wind_world.{a}" for a in "xyz")
"""The trace columns of the wind (ENU, m/s) that the arrow shows."""


@dataclass(frozen=True)
class Flight:
    """What a page shows: the vehicle's poses over time, the reference and the waypoints."""

    vehicle: str
    mission: str
    time_s: np.ndarray = field(repr=False)
    position: np.ndarray = field(repr=False)
    """(N, 3) ENU position (m)."""
    attitude: np.ndarray = field(repr=False)
    """(N, 4) unit quaternion [w, x, y, z], body to world."""
    reference: np.ndarray | None = field(repr=False)
    """(N, 3) reference position over time (RDD2), or None (the route is the reference)."""
    waypoints: np.ndarray = field(repr=False)
    """(M, 3) ENU waypoints (m)."""
    source: str = ""
    """Where the poses came from (``simulated ...`` or the trace file)."""
    wind: np.ndarray | None = field(default=None, repr=False)
    """(N, 3) ENU wind at the vehicle (m/s), drawn as an arrow above it; None for a still-air trace."""
    planned_path: np.ndarray | None = field(default=None, repr=False)
    """(K, 3) the path the outer loop plans (the registry's ``planned_path``; CUBS2, ENU m), or None."""


# --- missions and traces ---------------------------------------------------------------------------


def resolve(spec: str):
    """The mission ``VEHICLE/NAME``, a bare ``NAME`` that exactly one vehicle has, or a mission file path."""
    if spec.endswith(".toml"):
        return missions.load(spec)
    vehicles = registry.vehicles()
    vehicle, sep, name = spec.partition("/")
    if sep:
        if vehicle not in vehicles:
            raise ValueError(f"unknown vehicle {vehicle!r} in {spec!r}; vehicles: {', '.join(vehicles)}")
        available = missions.missions(vehicle)
        if name not in available:
            raise ValueError(f"{vehicle} has no mission {name!r}; available: {', '.join(available)}")
        return available[name]
    found = [m for v in vehicles for n, m in missions.missions(v).items() if n == spec]
    if len(found) != 1:
        names = ", ".join(f"{v}/{n}" for v in vehicles for n in missions.missions(v))
        what = "no" if not found else "more than one"
        raise ValueError(f"{what} vehicle has a mission {spec!r}; missions: {names}")
    return found[0]


def read_trace(path) -> Trace:
    """A trace.csv (header row, then numbers) as a :class:`Trace`; ``ValueError`` naming the line otherwise."""
    path = Path(path)
    try:
        with open(path, newline="") as fh:
            reader = csv.reader(fh)
            header = next(reader, None)
            if not header:
                raise ValueError(f"{path}: empty trace (no header row)")
            rows = []
            for line, row in enumerate(reader, start=2):
                if not row:
                    continue
                if len(row) != len(header):
                    raise ValueError(f"{path} line {line}: {len(row)} values, the header has {len(header)} columns")
                try:
                    rows.append([float(v) for v in row])
                except ValueError:
                    bad = next(v for v in row if not _is_float(v))
                    raise ValueError(f"{path} line {line}: not a number: {bad!r}") from None
    except UnicodeDecodeError:
        raise ValueError(f"{path}: not a text CSV file") from None
    except csv.Error as err:
        raise ValueError(f"{path}: not a CSV file ({err})") from None
    if not rows:
        raise ValueError(f"{path}: the trace has a header but no rows")
    try:
        return Trace(tuple(header), np.array(rows, dtype=float))
    except ValueError as err:
        raise ValueError(f"{path}: {err}") from None


def _is_float(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def fly(mission, duration_s: float | None = None) -> Trace:
    """Simulate ``mission`` (or its first ``duration_s``) and return its trace."""
    flown = flights.fly(mission, duration_s=duration_s)
    return Trace(flown.columns, flown.data)


def flight(mission, trace: Trace, source: str = "", duration_s: float | None = None) -> Flight:
    """The :class:`Flight` of ``mission`` in ``trace`` (cut at ``duration_s``); ``ValueError`` if unusable."""
    vehicle = mission.vehicle
    prefix = lambda p: any(c.startswith(p) for c in trace.columns)  # noqa: E731
    marker = registry.vehicle(vehicle).trace_marker
    if not prefix(marker):
        other = next((v for v in registry.vehicles().values() if prefix(v.trace_marker)), None)
        if other is not None:
            raise ValueError(f"{source or 'trace'}: a {other.name} trace ({other.trace_marker}.* columns), "
                             f"not {vehicle}'s")
    missing = [c for c in POSITION + ATTITUDE if c not in trace.columns]
    if missing:
        raise ValueError(f"{source or 'trace'}: no column {missing[0]!r} (a playback needs "
                         f"plant.state.position_world.x/y/z and plant.state.attitude.w/x/y/z)")
    t = np.asarray(trace.time_s, dtype=float)
    keep = np.ones(len(t), dtype=bool) if duration_s is None else t <= duration_s + 1e-9
    if not keep.any():
        raise ValueError(f"{source or 'trace'}: no row at or before {duration_s:g} s")
    t = t[keep]
    position = np.column_stack([trace.column(c)[keep] for c in POSITION])
    attitude = np.column_stack([trace.column(c)[keep] for c in ATTITUDE])
    reference = None
    if all(c in trace.columns for c in REFERENCE):
        reference = np.column_stack([trace.column(c)[keep] for c in REFERENCE])
    for name, values in (("time_s", t), ("position", position), ("attitude", attitude), ("reference", reference)):
        if values is not None and not np.all(np.isfinite(values)):
            row = int(np.flatnonzero(~np.all(np.isfinite(values.reshape(len(t), -1)), axis=1))[0])
            raise ValueError(f"{source or 'trace'}: non-finite {name} at row {row + 1} (t = {t[row]:g} s)")
    if len(t) > 1 and np.any(np.diff(t) <= 0):
        row = int(np.flatnonzero(np.diff(t) <= 0)[0]) + 1
        raise ValueError(f"{source or 'trace'}: time_s does not increase at row {row + 1} (t = {t[row]:g} s)")
    norm = np.linalg.norm(attitude, axis=1)
    if np.any(np.abs(norm - 1.0) > 1e-3):
        row = int(np.flatnonzero(np.abs(norm - 1.0) > 1e-3)[0])
        raise ValueError(f"{source or 'trace'}: attitude quaternion of norm {norm[row]:.6g} at row {row + 1} "
                         f"(t = {t[row]:g} s); a unit quaternion is expected")
    wind = None
    if all(c in trace.columns for c in WIND):
        wind = np.nan_to_num(np.column_stack([trace.column(c)[keep] for c in WIND]))
    planner = registry.vehicle(vehicle).planned_path
    planned = None if planner is None else np.asarray(planner(mission), dtype=float).reshape(-1, 3)
    return Flight(vehicle, mission.name, t, position, attitude / norm[:, None], reference,
                  np.asarray(mission.waypoints_enu_m, dtype=float).reshape(-1, 3), source, wind, planned)


# --- the scene -------------------------------------------------------------------------------------


def _chunks(n: int, pieces: int) -> list[tuple[int, int]]:
    """``pieces`` index ranges [a, b] (b inclusive) covering 0..n-1, consecutive ranges sharing an end."""
    edges = np.unique(np.linspace(0, n - 1, pieces + 1).round().astype(int))
    return [(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:])] or [(0, n - 1)]


def _caption(f: Flight, scale: float, frames: int, fps: float) -> str:
    shown = f"{f.time_s[-1] - f.time_s[0]:.1f} s"
    ref = "reference trajectory" if f.reference is not None else "reference route"
    scale_text = "true size" if scale == 1.0 else f"drawn {scale:.3g}x its size for visibility"
    return (f"<div id='playback-caption' style=\"position:fixed;left:0.6em;bottom:0.5em;z-index:10;"
            f"font:13px system-ui,sans-serif;color:#111;background:rgba(255,255,255,0.8);padding:0.35em 0.6em;"
            f"border-radius:4px;pointer-events:none\"><b>{html.escape(f.vehicle.upper())} mission "
            f"{html.escape(f.mission)}</b> &middot; {shown}, {frames} frames at {fps:g} fps &middot; "
            f"{html.escape(f.source)}<br>vehicle {scale_text}; "
            f"<span style='color:#1f5fd1'>flown trail</span>, <span style='color:#e07b00'>{ref}</span>, "
            f"<span style='color:#c0392b'>waypoints</span>"
            + ("; <span style='color:#1a8cbf'>wind arrow</span> (ENU, length by speed)" if f.wind is not None else "")
            + "; timeline: Animations in the controls</div>")


def render(f: Flight, fps: float = DEFAULT_FPS, vehicle_scale: float | None = None) -> str:
    """The self-contained Meshcat page of ``f`` (module docstring), as HTML text."""
    from pydrake.common.eigen_geometry import Quaternion
    from pydrake.geometry import Box, Meshcat, MeshcatParams, Sphere
    from pydrake.math import RigidTransform, RotationMatrix

    if not (math.isfinite(fps) and 1.0 <= fps <= 240.0):
        raise ValueError(f"fps must be within [1, 240], got {fps!r}")
    if vehicle_scale is not None and not (math.isfinite(vehicle_scale) and vehicle_scale > 0):
        raise ValueError(f"vehicle scale must be > 0, got {vehicle_scale!r}")
    parts, size = registry.vehicle(f.vehicle).playback_geometry()

    points = [f.position, f.waypoints] + ([f.reference] if f.reference is not None else [])
    allp = np.vstack(points)
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    extent = float(max(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2], 1.0))
    scale = vehicle_scale if vehicle_scale is not None else max(1.0, extent * VISIBLE_FRACTION / size)

    logger = logging.getLogger("drake")
    level = logger.level
    logger.setLevel(logging.WARNING)  # Meshcat's "listening at http://localhost:..." line
    try:
        meshcat = Meshcat(MeshcatParams(host="localhost", port=0))
    finally:
        logger.setLevel(level)

    # ground: under the flown area plus a margin, top face at z = 0 (just below, so the grid shows on it)
    margin = max(2.0, 0.15 * extent)
    gx, gy = hi[0] - lo[0] + 2 * margin, hi[1] - lo[1] + 2 * margin
    thickness = 0.02 * max(1.0, extent / 20.0)
    meshcat.SetObject(PATHS["ground"], Box(gx, gy, thickness), rgba(0.62, 0.72, 0.55))
    gap = 0.002 * max(1.0, extent / 20.0)  # ground top just below z = 0, grid just above (no z-fighting)
    meshcat.SetTransform(PATHS["ground"], RigidTransform([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, -thickness / 2 - gap]))

    # a grid on the ground (Meshcat's own 20 m grid hidden: it would not match the area), and more light
    cx, cy = (lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2
    spacing = _nice_spacing(max(gx, gy) / 12.0)
    xs = np.arange(math.ceil((cx - gx / 2) / spacing), math.floor((cx + gx / 2) / spacing) + 1) * spacing
    ys = np.arange(math.ceil((cy - gy / 2) / spacing), math.floor((cy + gy / 2) / spacing) + 1) * spacing
    lift = gap
    start = np.array([[x, cy - gy / 2, lift] for x in xs] + [[cx - gx / 2, y, lift] for y in ys]).T
    end = np.array([[x, cy + gy / 2, lift] for x in xs] + [[cx + gx / 2, y, lift] for y in ys]).T
    meshcat.SetLineSegments(f"{PATHS['ground']}_grid", start, end, 1.0, rgba(0.92, 0.96, 0.88, 0.8))
    meshcat.SetProperty("/Grid", "visible", False)
    meshcat.SetProperty("/Axes", "visible", False)
    meshcat.SetProperty("/Lights/AmbientLight/<object>", "intensity", 1.0)
    meshcat.SetProperty("/Lights/FillLight/<object>", "intensity", 0.8)
    if extent > 10.0:  # Meshcat's point lights sit about 2 m from the origin: a hot spot on a large ground
        for light in ("PointLightNegativeX", "PointLightPositiveX"):
            meshcat.SetProperty(f"/Lights/{light}/<object>", "intensity", 0.0)

    radius = max(0.06, 0.008 * extent)
    for i, w in enumerate(f.waypoints):
        path = f"{PATHS['waypoints']}/wp{i:02d}"
        meshcat.SetObject(path, Sphere(radius), rgba(0.85, 0.2, 0.15, 0.85))
        meshcat.SetTransform(path, RigidTransform(w))
    route = f.reference if f.reference is not None else f.waypoints
    meshcat.SetLine(PATHS["reference"], np.ascontiguousarray(route[_decimate(len(route), 4000)].T), 2.0,
                    rgba(0.88, 0.48, 0.0))
    if f.reference is not None:
        meshcat.SetObject(PATHS["reference_marker"], Sphere(radius * 0.6), rgba(0.88, 0.48, 0.0, 0.9))
    if f.planned_path is not None:
        planned = f.planned_path
        meshcat.SetLine(PATHS["planned_path"], np.ascontiguousarray(planned[_decimate(len(planned), 4000)].T), 2.0,
                        rgba(0.1, 0.6, 0.2))

    model = f"{PATHS['vehicle']}/model"
    for name, shape, pose, color in parts:
        meshcat.SetObject(f"{model}/{name}", shape, color)
        meshcat.SetTransform(f"{model}/{name}", pose)
    meshcat.SetTransform(model, np.diag([scale, scale, scale, 1.0]))

    # frames: the trace decimated to fps (nearest row at or before each frame time)
    t0 = f.time_s[0]
    frame_times = np.arange(int(math.floor((f.time_s[-1] - t0) * fps + 1e-9)) + 1) / fps
    rows = np.clip(np.searchsorted(f.time_s - t0, frame_times + 1e-9, side="right") - 1, 0, len(f.time_s) - 1)
    trail_rows = _decimate(len(f.time_s), 6000)
    chunks = _chunks(len(trail_rows), min(TRAIL_SEGMENTS, max(1, len(trail_rows) - 1)))

    w, x, y, z = f.attitude[0]  # the scene as it stands before the animation plays: the first frame
    meshcat.SetTransform(PATHS["vehicle"], RigidTransform(RotationMatrix(Quaternion(w, x, y, z)), f.position[0]))
    if f.reference is not None:
        meshcat.SetTransform(PATHS["reference_marker"], RigidTransform(f.reference[0]))
    arrow_scale = 0.0
    if f.wind is not None:  # a unit arrow along +x (shaft and head), scaled and turned to the wind per frame
        arrow_scale = 0.15 * extent / max(float(np.max(np.linalg.norm(f.wind, axis=1))), 1e-9)
        shaft = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]).T
        head = np.array([[1.0, 0.0, 0.0], [0.75, 0.18, 0.0], [1.0, 0.0, 0.0], [0.75, -0.18, 0.0]]).T
        meshcat.SetLineSegments(f"{PATHS['wind']}/shape/arrow", shaft[:, :1], shaft[:, 1:], 4.0, rgba(0.1, 0.55, 0.75))
        meshcat.SetLineSegments(f"{PATHS['wind']}/shape/head", head[:, 0::2], head[:, 1::2], 4.0, rgba(0.1, 0.55, 0.75))
        pose, length = _wind_pose(f.wind[0], f.position[0], arrow_scale, extent)
        meshcat.SetTransform(PATHS["wind"], pose)
        meshcat.SetProperty(f"{PATHS['wind']}/shape", "scale", [length] * 3)
    meshcat.StartRecording(frames_per_second=fps, set_visualizations_while_recording=False)
    for time_k, row in zip(frame_times, rows):
        w, x, y, z = f.attitude[row]
        pose = RigidTransform(RotationMatrix(Quaternion(w, x, y, z)), f.position[row])
        meshcat.SetTransform(PATHS["vehicle"], pose, time_k)
        if f.reference is not None:
            meshcat.SetTransform(PATHS["reference_marker"], RigidTransform(f.reference[row]), time_k)
        if f.wind is not None:
            pose, length = _wind_pose(f.wind[row], f.position[row], arrow_scale, extent)
            meshcat.SetTransform(PATHS["wind"], pose, time_k)
            meshcat.SetProperty(f"{PATHS['wind']}/shape", "scale", [length] * 3, time_k)
    for i, (a, b) in enumerate(chunks):
        path = f"{PATHS['trail']}/seg{i:03d}"
        meshcat.SetLine(path, np.ascontiguousarray(f.position[trail_rows[a:b + 1]].T), 3.0, rgba(0.12, 0.37, 0.82))
        shown_at = f.time_s[trail_rows[b]] - t0
        meshcat.SetProperty(path, "visible", False, 0.0)
        meshcat.SetProperty(path, "visible", True, float(min(shown_at, frame_times[-1])))
    meshcat.StopRecording()
    recording = meshcat.get_mutable_recording()
    recording.set_autoplay(True)
    recording.set_loop_mode(recording.LoopMode.kLoopOnce)
    recording.set_clamp_when_finished(True)
    meshcat.PublishRecording()

    # the camera: south-west of and above the flown area, seeing all of it
    centre = (lo + hi) / 2
    radius_view = 0.5 * float(np.linalg.norm(hi - lo)) + margin * 0.5
    distance = max(1.5, 1.15 * radius_view / math.tan(math.radians(37.5)))
    direction = np.array([-0.35, -1.0, 0.75])
    camera = centre + distance * direction / np.linalg.norm(direction)
    meshcat.SetCamera(Meshcat.PerspectiveCamera(fov=75.0, aspect=1.0, near=max(0.01, distance / 200.0),
                                                far=max(100.0, 6.0 * distance), zoom=1.0))
    meshcat.SetCameraPose(camera, centre)

    page = meshcat.StaticHtml()
    del meshcat
    title = f"{f.vehicle.upper()} {f.mission}: flight-diagrams playback"
    page = page.replace("<title>Drake MeshCat</title>", f"<title>{html.escape(title)}</title>", 1)
    return page.replace("<body>", "<body>\n" + _caption(f, scale, len(frame_times), fps), 1)


def _wind_pose(wind, position, scale: float, extent: float):
    """``(pose, length)``: the unit +x wind arrow's pose (above the vehicle, along ``wind``) and its length
    (``scale`` m per m/s of wind speed)."""
    from pydrake.math import RigidTransform, RotationMatrix

    speed = float(np.linalg.norm(wind))
    x = np.asarray(wind, dtype=float) / speed if speed > 1e-9 else np.array([1.0, 0.0, 0.0])
    helper = np.array([0.0, 0.0, 1.0]) if abs(x[2]) < 0.9 else np.array([0.0, 1.0, 0.0])
    y = np.cross(helper, x)
    y /= np.linalg.norm(y)
    R = RotationMatrix(np.column_stack([x, y, np.cross(x, y)]))
    return RigidTransform(R, np.asarray(position, dtype=float) + np.array([0.0, 0.0, 0.06 * extent])), \
        max(scale * speed, 1e-6)


def _nice_spacing(rough: float) -> float:
    """The 1-2-5 grid spacing nearest above ``rough`` (m)."""
    power = 10.0 ** math.floor(math.log10(rough))
    return next(m * power for m in (1.0, 2.0, 5.0, 10.0) if m * power >= rough)


def _decimate(n: int, most: int) -> np.ndarray:
    """At most ``most`` indices of 0..n-1, evenly spread, first and last included."""
    if n <= most:
        return np.arange(n)
    return np.unique(np.linspace(0, n - 1, most).round().astype(int))


# --- entry points ----------------------------------------------------------------------------------


def for_report(mission, trace: Trace | None) -> str | None:
    """The playback page ``qualify`` writes beside a mission's report, or None.

    None when there is no trace, or (with a one-line warning on stderr) when the trace cannot be
    shown: the page is a view of the evidence, not a criterion, so it never fails a mission.
    """
    if trace is None:
        return None
    try:
        return render(flight(mission, trace, source="replayed from trace.csv (qualify)"))
    except Exception as err:  # noqa: BLE001 - see the docstring
        print(f"playback {mission.vehicle}/{mission.name}: not written: {type(err).__name__}: {err}", file=sys.stderr)
        return None


def default_out(mission) -> Path:
    """``artifacts/playback/<vehicle>/<mission>.html`` (plain names, checked to stay under ``artifacts``)."""
    return artifacts.under(Path("artifacts"), "playback", mission.vehicle, f"{mission.name}.html")


def run(spec: str, out=None, duration_s: float | None = None, trace_path=None, fps: float = DEFAULT_FPS,
        vehicle_scale: float | None = None, stream=None) -> int:
    """The ``playback`` command: resolve, fly or read, render, write; ``ValueError``/``OSError`` on bad input."""
    stream = stream or sys.stdout
    mission = resolve(spec)
    if duration_s is not None and not (math.isfinite(duration_s) and duration_s > 0):
        raise ValueError(f"--duration must be > 0 s, got {duration_s!r}")
    if not (math.isfinite(fps) and 1.0 <= fps <= 240.0):
        raise ValueError(f"--fps must be within [1, 240], got {fps!r}")
    if vehicle_scale is not None and not (math.isfinite(vehicle_scale) and vehicle_scale > 0):
        raise ValueError(f"--vehicle-scale must be > 0, got {vehicle_scale!r}")
    out = Path(out) if out is not None else default_out(mission)
    if out.is_dir():
        raise ValueError(f"--out {out} is a folder; give a file name (e.g. {out / (mission.name + '.html')})")
    if trace_path is not None:
        trace = read_trace(trace_path)
        shown = flight(mission, trace, source=f"replayed from {trace_path}", duration_s=duration_s)
    else:
        length = mission.duration_s if duration_s is None else min(duration_s, mission.duration_s)
        print(f"flying {mission.vehicle}/{mission.name} for {length:g} s ...", file=sys.stderr, flush=True)
        shown = flight(mission, fly(mission, length), source=f"simulated {length:g} s")
    page = render(shown, fps, vehicle_scale)
    artifacts.write_text(out, page)
    print(f"{out} ({len(page.encode()) / 1e6:.2f} MB)", file=stream)
    return 0
