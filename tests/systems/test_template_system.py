"""systems.template_system: pydrake's template scope lookup from one frame gives the module the stack walk gave."""

from __future__ import annotations

import importlib
import inspect
import subprocess
import sys
import textwrap
from pathlib import Path

from pydrake.autodiffutils import AutoDiffXd
from pydrake.common import cpp_template
from pydrake.systems import scalar_conversion

from systems.template_system import TemplateSystem, module_from_stack

ROOT = Path(__file__).resolve().parents[2]


def _stack_walk(frame=2):
    """pydrake's own lookup, written out: the module of ``inspect.stack()[frame]``."""
    return inspect.getmodule(inspect.stack()[frame][0])


def test_the_one_frame_lookup_names_the_module_of_the_stack_walk(tmp_path):
    # a caller in another module, two and three levels up, as pydrake asks from its constructors
    (tmp_path / "scope_probe.py").write_text(textwrap.dedent("""
        def call(lookup, frame):
            def pydrake_constructor():
                return lookup(frame)
            return pydrake_constructor()
    """))
    sys.path.insert(0, str(tmp_path))
    try:
        probe = importlib.import_module("scope_probe")
        for frame in (1, 2, 3):
            assert probe.call(module_from_stack, frame) is probe.call(_stack_walk, frame)
        assert probe.call(module_from_stack, 2) is probe
        assert probe.call(module_from_stack, 3) is sys.modules[__name__]
    finally:
        sys.path.remove(str(tmp_path))
        sys.modules.pop("scope_probe", None)


def test_pydrake_uses_it_and_the_templates_keep_their_modules():
    assert cpp_template._get_module_from_stack is module_from_stack
    assert scalar_conversion._get_module_from_stack is module_from_stack
    assert TemplateSystem is scalar_conversion.TemplateSystem
    from controllers import analysis
    from systems import rigid_body
    from vehicles.templates import quadrotor
    from vehicles.templates.fixed_wing import plant
    for module, template in ((quadrotor, quadrotor.QuadrotorPlant_), (plant, plant.FixedWingPlant_),
                             (rigid_body, rigid_body.RigidBody6DOF_), (analysis, analysis.ContinuousCascade_)):
        assert template._scope is module
        # an instantiation's scalar-conversion methods are pydrake's (defined in its scalar_conversion)
        assert template[AutoDiffXd].ToScalarType._scope is scalar_conversion


def test_a_fresh_process_imports_the_templates_through_it():
    code = ("import pydrake.common.cpp_template as c, vehicles.templates.quadrotor; "
            "print(c._get_module_from_stack.__module__)")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "systems.template_system"
