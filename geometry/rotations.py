"""Rotation representations behind one protocol, and the checked functional conversions.

Every representation implements :class:`Rotation`: ``identity``, ``compose``,
``inverse``, ``exp``, ``log``, ``to_matrix``, ``from_matrix`` and the two
invariant errors. They all represent the same group SO(3) (active, body to
world), so any of them can carry the rotation of :func:`geometry.se3.over` or
:func:`geometry.se23.over`:

==============  ===================  ==========================================
instance        element              notes
==============  ===================  ==========================================
``QUATERNION``  (4,) ``[w, x, y, z]``  Hamilton; results canonical ``w >= 0``
``DCM``         (3, 3) matrix          the matrix itself
``MRP``         (3,) ``tan(theta/4) axis``  kept in the principal chart ``|r| <= 1``
``EULER[name]`` (3,) angles (rad)      24 conventions, e.g. ``"B321"``, ``"S123"``
==============  ===================  ==========================================

Euler angles are in the order the sequence names its rotations: ``B321`` is
body-fixed (intrinsic) z, then y, then x, with angles (yaw, pitch, roll) and
``R = Rz(yaw) Ry(pitch) Rx(roll)``; ``S123`` is space-fixed (extrinsic) x, y, z
with ``R = Rz(a3) Ry(a2) Rx(a1)``.

The functional conversions (``quaternion_to_matrix`` ...) check their input:
a quaternion must be unit, a matrix must be a rotation, a sequence name must be
one of :data:`geometry.euler.SEQUENCES`; otherwise ``ValueError`` names the
argument and the value.
"""

from __future__ import annotations

import numpy as np

from . import euler, mrp, quaternion, so3
from ._scalar import rotation_matrix, unit_quaternion, vector


class Rotation:
    """The protocol every rotation representation implements."""

    name: str

    def identity(self):
        raise NotImplementedError

    def compose(self, a, b):
        """``a b``: apply ``b``, then ``a``."""
        raise NotImplementedError

    def inverse(self, a):
        raise NotImplementedError

    def exp(self, v):
        """The element of the rotation vector ``v`` (rad)."""
        raise NotImplementedError

    def log(self, a) -> np.ndarray:
        """The rotation vector (rad), angle in ``[0, pi]``."""
        raise NotImplementedError

    def to_matrix(self, a) -> np.ndarray:
        raise NotImplementedError

    def from_matrix(self, R):
        raise NotImplementedError

    def left_invariant_error(self, reference, actual) -> np.ndarray:
        """``Log(reference^-1 actual)``, in the reference (body) frame."""
        return self.log(self.compose(self.inverse(reference), actual))

    def right_invariant_error(self, reference, actual) -> np.ndarray:
        """``Log(actual reference^-1)``, in the spatial (world) frame."""
        return self.log(self.compose(actual, self.inverse(reference)))

    def __repr__(self) -> str:
        return f"<rotation representation {self.name}>"


class Quaternion(Rotation):
    name = "quaternion"

    def identity(self):
        return np.array([1.0, 0.0, 0.0, 0.0])

    def compose(self, a, b):
        return quaternion.canonical(quaternion.product(a, b))

    def inverse(self, a):
        return quaternion.canonical(quaternion.conjugate(a))

    def exp(self, v):
        return quaternion.canonical(quaternion.exp(v))

    def log(self, a):
        return quaternion.log(a)

    def to_matrix(self, a):
        return quaternion.to_matrix(a)

    def from_matrix(self, R):
        return quaternion.from_matrix(R)


class Dcm(Rotation):
    name = "dcm"

    def identity(self):
        return so3.identity()

    def compose(self, a, b):
        return so3.compose(a, b)

    def inverse(self, a):
        return so3.inverse(a)

    def exp(self, v):
        return so3.exp(v)

    def log(self, a):
        return so3.log(a)

    def to_matrix(self, a):
        return np.array(a, copy=True)

    def from_matrix(self, R):
        return np.array(R, copy=True)


class Mrp(Rotation):
    name = "mrp"

    def identity(self):
        return np.zeros(3)

    def compose(self, a, b):
        return mrp.product(a, b)

    def inverse(self, a):
        return mrp.inverse(a)

    def exp(self, v):
        return mrp.exp(v)

    def log(self, a):
        return mrp.log(a)

    def to_matrix(self, a):
        return mrp.to_matrix(a)

    def from_matrix(self, R):
        return mrp.from_quaternion(quaternion.from_matrix(R))


class Euler(Rotation):
    """Euler angles of one of the 24 conventions; group operations go through the matrix."""

    def __init__(self, sequence: str):
        euler.parse_sequence(sequence)
        self.name = sequence

    def identity(self):
        return np.zeros(3)

    def compose(self, a, b):
        return self.from_matrix(self.to_matrix(a) @ self.to_matrix(b))

    def inverse(self, a):
        return self.from_matrix(self.to_matrix(a).T)

    def exp(self, v):
        return self.from_matrix(so3.exp(v))

    def log(self, a):
        return so3.log(self.to_matrix(a))

    def to_matrix(self, a):
        return euler.to_matrix(a, self.name)

    def from_matrix(self, R):
        return euler.from_matrix(R, self.name)


QUATERNION = Quaternion()
DCM = Dcm()
MRP = Mrp()
EULER = {name: Euler(name) for name in euler.SEQUENCES}
"""The 24 Euler conventions by name ("B121" ... "S321")."""


def representation(name: str) -> Rotation:
    """The representation called ``name``: "quaternion", "dcm", "mrp" or an Euler convention."""
    fixed = {"quaternion": QUATERNION, "dcm": DCM, "mrp": MRP}
    if name in fixed:
        return fixed[name]
    if name in EULER:
        return EULER[name]
    raise ValueError(
        f"representation must be one of quaternion, dcm, mrp or an Euler convention "
        f"({', '.join(euler.SEQUENCES)}), got {name!r}"
    )


def quaternion_to_matrix(q_wxyz) -> np.ndarray:
    """The rotation matrix (body to world) of a unit quaternion ``[w, x, y, z]``."""
    return quaternion.to_matrix(unit_quaternion(q_wxyz, "q_wxyz"))


def matrix_to_quaternion(R) -> np.ndarray:
    """The unit quaternion ``[w, x, y, z]`` with ``w >= 0`` of a rotation matrix."""
    return quaternion.from_matrix(rotation_matrix(R, "R"))


def mrp_to_matrix(m) -> np.ndarray:
    """The rotation matrix of modified Rodrigues parameters ``m = tan(theta/4) axis``."""
    return mrp.to_matrix(vector(m, 3, "m"))


def matrix_to_mrp(R) -> np.ndarray:
    """The principal-chart MRP (``|m| <= 1``) of a rotation matrix."""
    return MRP.from_matrix(rotation_matrix(R, "R"))


def euler_to_matrix(angles, sequence: str) -> np.ndarray:
    """The rotation matrix of Euler ``angles`` (rad, in the order ``sequence`` names them)."""
    return euler.to_matrix(angles, sequence)


def matrix_to_euler(R, sequence: str) -> np.ndarray:
    """The principal-range Euler angles (rad) of a rotation matrix in convention ``sequence``."""
    return euler.from_matrix(rotation_matrix(R, "R"), sequence)
