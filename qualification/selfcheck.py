"""``flight-diagrams selfcheck``: a short numerical self-check of the geometry layer.

Each row is an identity that must hold, its residual and its tolerance; the
command exits 1 when any residual exceeds its tolerance.
"""

from __future__ import annotations

import sys

import numpy as np

from geometry import euler, geodesy, rotations, se2, se3, se23, so2, so3

WGS84_POLAR_RADIUS_M = 6356752.314245  # published WGS-84 semi-minor axis


def _max(a) -> float:
    return float(np.max(np.abs(np.asarray(a, dtype=float))))


def checks() -> list[tuple[str, float, float]]:
    """``(identity, residual, tolerance)`` rows."""
    rows = []
    groups = {
        "SO(2)": (so2, [0.7]),
        "SE(2)": (se2, [1.0, 2.0, 0.3]),
        "SO(3)": (so3, [0.1, 0.2, 0.3]),
        "SE(3)": (se3, [0.1, 0.2, 0.3, 0.4, 0.5, 0.6]),
        "SE_2(3)": (se23, [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9]),
    }
    for name, (G, xi) in groups.items():
        xi = np.array(xi)
        X = G.exp(xi)
        rows.append((f"{name} log(exp(xi)) = xi", _max(G.log(X) - xi), 1e-12))
        rows.append((f"{name} X X^-1 = I", _max(G.compose(X, G.inverse(X)) - G.identity()), 1e-12))
        rows.append((f"{name} J_l J_l^-1 = I", _max(G.left_jacobian(xi) @ G.left_jacobian_inverse(xi) - np.eye(G.DIM)), 1e-12))
        rows.append((f"{name} J_l = Ad(X) J_r", _max(G.left_jacobian(xi) - G.adjoint(X) @ G.right_jacobian(xi)), 1e-12))
    R = so3.exp([0.3, -0.2, 0.4])
    rows.append(("quaternion <-> matrix", _max(rotations.quaternion_to_matrix(rotations.matrix_to_quaternion(R)) - R), 1e-12))
    rows.append(("MRP <-> matrix", _max(rotations.mrp_to_matrix(rotations.matrix_to_mrp(R)) - R), 1e-12))
    worst = max(
        _max(rotations.euler_to_matrix(rotations.matrix_to_euler(R, seq), seq) - R) for seq in euler.SEQUENCES
    )
    rows.append((f"{len(euler.SEQUENCES)} Euler conventions <-> matrix", worst, 1e-9))
    X0 = se23.from_parts(np.eye(3), [1.0, 2.0, -0.5], [0.2, -0.1, 0.3])
    p1 = se23.parts(se23.exp_mixed(X0, np.zeros(9), np.zeros(9), [[0.0, 0.25], [0.0, 0.0]]))[1]
    rows.append(("exp_mixed p1 = p0 + 0.25 v0", _max(p1 - [1.05, 1.975, -0.425]), 1e-12))
    origin = geodesy.GeodeticOrigin(40.4237, -86.9212, 180.0)
    enu = np.array([100e3, -50e3, 250.0])
    back = np.array(origin.to_enu(*origin.to_geodetic(*enu)))
    rows.append(("WGS-84 ENU -> geodetic -> ENU at 100 km (m)", _max(back - enu), 1e-9))
    pole = geodesy.geodetic_to_ecef(90.0, 0.0, 0.0)
    rows.append(("WGS-84 pole ECEF z = b (m)", abs(float(pole[2]) - WGS84_POLAR_RADIUS_M), 1e-6))
    return rows


def run(out=None) -> int:
    """Print the table; 0 when every residual is within its tolerance, 1 otherwise."""
    out = out or sys.stdout
    rows = checks()
    width = max(len(name) for name, _, _ in rows)
    print(f"{'geometry self-check':<{width}}  {'residual':>10}  {'tolerance':>9}  verdict", file=out)
    failed = 0
    for name, residual, tol in rows:
        ok = residual <= tol
        failed += not ok
        print(f"{name:<{width}}  {residual:10.2e}  {tol:9.0e}  {'pass' if ok else 'FAIL'}", file=out)
    print(f"{len(rows) - failed} passed, {failed} failed", file=out)
    return 1 if failed else 0
