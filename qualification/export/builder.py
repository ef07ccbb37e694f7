"""Build one target's FMU with pythonfmu3: a generated slave script, the provenance, an atomic write.

The FMU's Python is a three-line script (:func:`slave_script`) that subclasses
:class:`qualification.export.slave.SystemSlave` with the target's name and the provenance of
this build (package version, git revision, dirty flag), so the FMU carries no copy of a model:
at run time it imports this package, which must be installed in the Python that runs it.
pythonfmu3 packs the script, its own runtime and ``provenance.json`` into ``resources/`` and
writes the model description by instantiating the slave once.
"""

from __future__ import annotations

import importlib.metadata
import json
import shutil
import tempfile
from pathlib import Path

from qualification import provenance
from qualification.artifacts import atomic_path

from .targets import Target


def build_provenance() -> dict:
    """Package version, git revision and dirty flag of the code that builds the FMU."""
    try:
        version = importlib.metadata.version("flight-diagrams")
    except importlib.metadata.PackageNotFoundError:
        version = None
    git = provenance.git_state()
    return {"package_version": version, "git_revision": git["revision"], "git_dirty": git["dirty"],
            "versions": provenance.versions()}


def slave_script(target: Target, prov: dict) -> str:
    """The FMU's slave module: the generic slave bound to ``target`` and this build's provenance."""
    keep = {k: prov[k] for k in ("package_version", "git_revision", "git_dirty")}
    return (f'"""FMI 3.0 Co-Simulation slave of flight-diagrams target {target.name} (generated)."""\n'
            "from pythonfmu3 import Fmi3Slave\n"
            "from qualification.export.slave import SystemSlave\n\n\n"
            f"class {target.model_name}(SystemSlave, Fmi3Slave):\n"
            f"    target = {target.name!r}\n"
            f"    provenance = {keep!r}\n")


def build_fmu(target: Target, out_dir, prov: dict | None = None) -> Path:
    """Write ``<out_dir>/<model name>.fmu`` for ``target`` (whole or not at all) and return its path."""
    from pythonfmu3 import FmuBuilder

    prov = build_provenance() if prov is None else prov
    out_dir = Path(out_dir)
    dest = out_dir / f"{target.model_name}.fmu"
    with tempfile.TemporaryDirectory(prefix=f"export-{target.name}-") as tmp:
        tmp = Path(tmp)
        script = tmp / f"{target.model_name.lower()}_slave.py"
        script.write_text(slave_script(target, prov))
        record = tmp / "provenance.json"
        record.write_text(json.dumps({"target": target.name, **prov}, indent=2) + "\n")
        built = FmuBuilder.build_FMU(script, dest=tmp / "fmu", project_files={record},
                                     canHandleVariableCommunicationStepSize=True)
        with atomic_path(dest) as staged:
            shutil.copyfile(built, staged)
    return dest
