"""The README's usage example runs as written."""

import re
from pathlib import Path

import numpy as np

README = Path(__file__).resolve().parent.parent / "README.md"


def test_readme_python_example_runs():
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), re.S)
    assert blocks, "README has no python example"
    namespace: dict = {}
    for block in blocks:
        exec(compile(block, str(README), "exec"), namespace)  # noqa: S102
    # the example's claims hold
    np.testing.assert_allclose(namespace["so3"].log(namespace["R"]), [0.1, 0.2, 0.3], atol=1e-15)
    assert namespace["q"][0] >= 0
    np.testing.assert_allclose([namespace["lat"], namespace["lon"], namespace["alt"]], [40.4246, -86.9200, 185.0], atol=1e-9)
    _, p1, v1 = namespace["se23"].parts(namespace["X1"])
    np.testing.assert_allclose(p1, [0.01, 0.0, 10.0], atol=1e-15)  # f cancels gravity: straight and level
    np.testing.assert_allclose(v1, [1.0, 0.0, 0.0], atol=1e-15)
    assert namespace["dubins_polynomial"].junction_continuity_residual(namespace["smooth"]) < 1e-12
    assert namespace["reference"].thrust_n > 0 and namespace["pose"].x > 0


def test_quickstart_shows_exactly_the_two_make_commands():
    text = README.read_text()
    quick = text.split("## Quickstart", 1)[1].split("##", 1)[0]
    commands = re.findall(r"^make (\w+)", quick, re.M)
    assert commands == ["qualify", "test"]
