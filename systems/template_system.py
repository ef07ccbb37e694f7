"""pydrake's ``TemplateSystem``, without the stack walk that cost every process 0.5 s of imports.

pydrake names the module that holds a template (``TemplateSystem.define``, and the ``ToScalarType`` /
``ToScalarTypeMaybe`` ``TemplateMethod`` that each instantiation adds) from the call stack with
``inspect.stack()[2]``. That builds the frame record of every frame on the stack, source context
included, and resolves each frame's module by scanning ``sys.modules``: at import time the stack is
deep in importlib, and the twelve lookups of the project's four templates took 0.5 s of the 1.3 s a
mission process spent importing (measured: 1.26-1.47 s with it, 0.81-0.93 s without; the same
cause as CPython issue 92041 and the ``sys._getframe`` fix several libraries made).

Importing this module replaces pydrake's private ``_get_module_from_stack`` (in
``pydrake.common.cpp_template`` and ``pydrake.systems.scalar_conversion``, which imports it by
name) with :func:`module_from_stack`: the module of the same frame (``frame`` levels above the
lookup), found from that one frame. Every template of the project imports ``TemplateSystem`` from
here. A pydrake without that function is left as it is.
"""

from __future__ import annotations

import inspect
import sys

from pydrake.common import cpp_template
from pydrake.systems import scalar_conversion
from pydrake.systems.scalar_conversion import TemplateSystem

__all__ = ["TemplateSystem", "module_from_stack"]


def module_from_stack(frame: int = 2):
    """The module of the frame ``frame`` levels above this call's frame (0: this function, 1: its caller), as
    pydrake's ``inspect.getmodule(inspect.stack()[frame][0])``, from that one frame."""
    return inspect.getmodule(sys._getframe(frame))


for _module in (cpp_template, scalar_conversion):
    if hasattr(_module, "_get_module_from_stack"):
        _module._get_module_from_stack = module_from_stack
