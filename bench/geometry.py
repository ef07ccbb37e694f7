"""Geometry micro-benchmarks: microseconds per call, and the ratio to a baseline measured in
the same process (SciPy's Rotation for the rotation functions, one 3x3 numpy matmul otherwise).

Run: ``make bench`` or ``.venv/bin/python bench/geometry.py``. Nothing here asserts a time.
"""

from __future__ import annotations

import _harness

_harness.drop_script_dir()

import numpy as np  # noqa: E402
from scipy.spatial.transform import Rotation as SciRotation  # noqa: E402

from geometry import geodesy, quaternion, rotations, se3, se23, so3  # noqa: E402

per_call_us = _harness.per_call_us


def main() -> None:
    v = np.array([0.1, -0.2, 0.3])
    R = so3.exp(v)
    q = quaternion.exp(v)
    q_xyzw = np.array([q[1], q[2], q[3], q[0]])
    xi6 = np.array([0.4, -0.2, 0.3, 0.08, -0.04, 0.06])
    X5 = se23.exp(np.arange(1, 10) / 10)
    B = np.array([[0.0, 0.01], [0.0, 0.0]])
    l = np.concatenate([np.zeros(3), [0.0, 0.0, 0.0981], [0.001, -0.002, 0.003]])
    origin = geodesy.GeodeticOrigin(40.4237, -86.9212, 180.0)
    n = 100_000
    rng = np.random.default_rng(0)
    lat = 40.4237 + rng.uniform(-0.5, 0.5, n)
    lon = -86.9212 + rng.uniform(-0.5, 0.5, n)
    alt = 180.0 + rng.uniform(-10, 500, n)

    matmul = per_call_us(lambda: R @ R, 200_000)
    rows = [
        ("so3.exp", per_call_us(lambda: so3.exp(v), 50_000), per_call_us(lambda: SciRotation.from_rotvec(v).as_matrix(), 20_000), "scipy from_rotvec"),
        ("so3.log", per_call_us(lambda: so3.log(R), 50_000), per_call_us(lambda: SciRotation.from_matrix(R).as_rotvec(), 20_000), "scipy as_rotvec"),
        ("so3.compose", per_call_us(lambda: so3.compose(R, R), 100_000), matmul, "numpy R @ R"),
        ("rotations.quaternion_to_matrix", per_call_us(lambda: rotations.quaternion_to_matrix(q), 50_000),
         per_call_us(lambda: SciRotation.from_quat(q_xyzw).as_matrix(), 20_000), "scipy from_quat"),
        ("quaternion.to_matrix (unchecked)", per_call_us(lambda: quaternion.to_matrix(q), 50_000),
         per_call_us(lambda: SciRotation.from_quat(q_xyzw).as_matrix(), 20_000), "scipy from_quat"),
        ("se3.exp", per_call_us(lambda: se3.exp(xi6), 20_000), matmul, "numpy R @ R"),
        ("se23.exp_mixed", per_call_us(lambda: se23.exp_mixed(X5, l, l, B), 5_000), matmul, "numpy R @ R"),
        ("geodesy to_enu (scalar)", per_call_us(lambda: origin.to_enu(40.5, -86.9, 200.0), 20_000), matmul, "numpy R @ R"),
        ("geodesy to_enu (per point, 1e5)", per_call_us(lambda: origin.to_enu(lat, lon, alt), 3, repeat=3) / n, matmul, "numpy R @ R"),
    ]
    print(f"{'operation':<34} {'us/call':>9}  {'baseline':>9}  {'ratio':>6}  baseline")
    for name, t, base, what in rows:
        print(f"{name:<34} {t:9.3f}  {base:9.3f}  {t / base:6.2f}  {what}")


if __name__ == "__main__":
    main()
