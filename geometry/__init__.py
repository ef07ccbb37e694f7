"""Pure-numpy geometry: Lie groups, rotation representations, analysis helpers, geodesy.

Modules
-------
``so2``, ``se2``, ``so3``, ``se3``, ``se23``
    Matrix Lie groups with one vocabulary (see :mod:`geometry.lie`): ``identity``,
    ``compose``, ``inverse``, ``exp``, ``log``, ``adjoint``, ``ad``, ``hat``, ``vee``,
    ``act``, ``left_jacobian``, ``right_jacobian`` and their inverses.
    :mod:`geometry.se3` and :mod:`geometry.se23` also build the group over any
    rotation representation; :mod:`geometry.se23` has the mixed exponential used
    by inertial navigation.
``rotations``
    The rotation-representation protocol with quaternion, DCM, MRP and the 24
    Euler conventions, and the functional conversions.
``quaternion``, ``mrp``, ``euler``
    The primitives of each representation.
``analysis``
    Attitude potential, rotation angle, chart checks, quadratic forms, contraction residual.
``linalg``
    Symmetrize, fail-closed SPD solve, covariance transform, Joseph update.
``geodesy``
    WGS-84 geodetic, ECEF and local ENU about a :class:`~geometry.geodesy.GeodeticOrigin`.

Conventions (stated once for the project in README.md): ENU world, FLU body,
Hamilton quaternions ``[w, x, y, z]`` active body-to-world, tangents translation
first and rotation last, right perturbation ``X Exp(xi)``, SI units, radians.
No module here imports Drake; every function except those of ``geodesy`` (float
only) also runs on numpy object arrays of pydrake ``AutoDiffXd``.
"""
