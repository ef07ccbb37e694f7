"""The numba policy (:mod:`systems.jit`): a kernel with stated argument types serves read-only and writable
arrays, from Python and from other kernels, with its one compiled version, refuses other types instead of
compiling again, and the element-wise assignments equal numpy's slice assignment."""

import numpy as np
import pytest

from geometry import quaternion
from systems import contact_kernel, jit, rigid_body_kernel


def test_a_stated_kernel_serves_every_caller_with_one_version():
    rng = np.random.default_rng(3)
    x = np.zeros(13)
    x[6:10] = quaternion.exp(rng.normal(size=3))
    frozen = x.copy()
    frozen.setflags(write=False)  # as Drake's BasicVector.value() hands it out
    for state in (x, frozen):
        np.testing.assert_allclose(rigid_body_kernel.rotation(state), quaternion.to_matrix(x[6:10]), atol=1e-15)
    points = rng.normal(size=(4, 3))
    heights = contact_kernel.point_heights(frozen, points)  # the optional output left out
    np.testing.assert_allclose(heights, x[2] + points @ quaternion.to_matrix(x[6:10])[2], atol=1e-14)
    contact_kernel.out_of_reach(x, points, -10.0, 0.25, 20.0)  # calls rotation from compiled code
    assert len(rigid_body_kernel.rotation.signatures) == 1
    assert len(contact_kernel.point_heights.signatures) == 2  # exactly the two stated forms


def test_a_stated_kernel_refuses_other_types_instead_of_compiling():
    x = np.zeros(26)
    x[6] = 1.0
    with pytest.raises(TypeError, match="No matching definition"):
        rigid_body_kernel.rotation(x[::2])  # strided
    with pytest.raises(TypeError, match="No matching definition"):
        rigid_body_kernel.rotation(np.zeros(13, dtype=np.float32))
    assert len(rigid_body_kernel.rotation.signatures) == 1


def test_the_assignments_equal_numpy_slice_assignment():
    rng = np.random.default_rng(4)
    source = rng.normal(size=(5, 7))
    want, got = np.zeros((9, 9)), np.zeros((9, 9))
    want[2:7, 1:8] = source
    jit.assign2(got[2:7, 1:8], source)
    np.testing.assert_array_equal(got, want)
    want[:, 3] = source[:, 0].sum() + np.arange(9.0)
    jit.assign1(got[:, 3], source[:, 0].sum() + np.arange(9.0))
    np.testing.assert_array_equal(got, want)


CALLEE = "from systems.jit import F8, kernel\n\n\n@kernel(inner=True)\ndef scale(x):\n    return {} * x\n"
CALLER = ("import sys\n\nimport callee\nfrom systems.jit import F8, kernel\n\n\n@kernel((F8,))\ndef twice(x):\n"
          "    return callee.scale(x) + callee.scale(x)\n\n\nprint(twice(1.5), sum(twice.stats.cache_hits.values()))\n")


def _run(folder, cache):
    import os
    import subprocess
    import sys
    from pathlib import Path

    root = str(Path(__file__).resolve().parents[2])
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache), PYTHONPATH=os.pathsep.join([str(folder), root]))
    out = subprocess.run([sys.executable, str(folder / "caller.py")], env=env, capture_output=True, text=True,
                         check=True)
    value, hits = out.stdout.split()
    return float(value), int(hits)


def test_an_edit_of_a_called_kernel_in_another_file_recompiles_its_caller(tmp_path):
    (tmp_path / "callee.py").write_text(CALLEE.format("2.0"))
    (tmp_path / "caller.py").write_text(CALLER)
    assert jit.call_tree_files(jit.assign1.py_func) == {jit.__file__}
    assert _run(tmp_path, tmp_path / "cache") == (6.0, 0)  # compiled
    assert _run(tmp_path, tmp_path / "cache") == (6.0, 1)  # loaded from the cache
    (tmp_path / "callee.py").write_text(CALLEE.format("3.0"))  # caller.py untouched
    assert _run(tmp_path, tmp_path / "cache") == (9.0, 0)  # numba alone would load 6.0
