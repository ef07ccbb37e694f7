"""The vocabulary every matrix Lie group module shares, and what is built from it.

Each of :mod:`geometry.so2`, :mod:`geometry.se2`, :mod:`geometry.so3`,
:mod:`geometry.se3` and :mod:`geometry.se23` is a module satisfying
:class:`LieGroup`: group elements are square matrices, tangents are vectors of
length ``DIM`` (translation first, rotation last). Learn one, know them all::

    from geometry import se3, lie
    X = se3.exp([0.1, 0.2, 0.3, 0.4, 0.5, 0.6])
    lie.plus(se3, X, [0, 0, 1, 0, 0, 0])      # X Exp(xi): right perturbation

Conventions: ``adjoint(X) @ xi`` satisfies ``X Exp(xi) X^-1 = Exp(Ad(X) xi)``;
``ad(a) @ b`` is the Lie bracket; ``left_jacobian``/``right_jacobian`` satisfy
``Exp(xi + d) ~= Exp(J_l d) Exp(xi) ~= Exp(xi) Exp(J_r d)``, and ``J_l = Ad(Exp(xi)) J_r``.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class LieGroup(Protocol):
    """The uniform API (implemented by modules; see the module docstring)."""

    DIM: int
    MATRIX_SIZE: int

    def identity(self) -> np.ndarray: ...
    def compose(self, a, b) -> np.ndarray: ...
    def inverse(self, X) -> np.ndarray: ...
    def exp(self, xi) -> np.ndarray: ...
    def log(self, X) -> np.ndarray: ...
    def hat(self, xi) -> np.ndarray: ...
    def vee(self, M) -> np.ndarray: ...
    def adjoint(self, X) -> np.ndarray: ...
    def ad(self, xi) -> np.ndarray: ...
    def act(self, X, p) -> np.ndarray: ...
    def left_jacobian(self, xi) -> np.ndarray: ...
    def right_jacobian(self, xi) -> np.ndarray: ...
    def left_jacobian_inverse(self, xi) -> np.ndarray: ...
    def right_jacobian_inverse(self, xi) -> np.ndarray: ...


def plus(group: LieGroup, X, xi) -> np.ndarray:
    """``X Exp(xi)``: the right (body-frame) perturbation of ``X``."""
    return group.compose(X, group.exp(xi))


def left_invariant_error(group: LieGroup, reference, actual) -> np.ndarray:
    """``Log(reference^-1 actual)``, expressed in the reference (body) frame.

    This is also the right-perturbation difference: ``plus(reference, error) == actual``.
    """
    return group.log(group.compose(group.inverse(reference), actual))


def right_invariant_error(group: LieGroup, reference, actual) -> np.ndarray:
    """``Log(actual reference^-1)``, expressed in the spatial (world) frame."""
    return group.log(group.compose(actual, group.inverse(reference)))
