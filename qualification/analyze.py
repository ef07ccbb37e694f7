"""Linear analysis of the shipped loops: ``flight-diagrams analyze CASE`` (``rdd2-hover``, ``cubs2-trim``).

The cases are the registered vehicles' ``analyses`` (:mod:`vehicles.registry`), named
``<vehicle>-<case>``; each is a function ``(**options) -> (summary, series)`` whose keyword
parameters say which options apply to it (``roa_samples``, ``roa_sos``, ``airspeed_m_s``).

What is analysed, case by case, is :mod:`qualification.analysis_cases` (every matrix from
Drake's ``Linearize``, reduced to tangent coordinates); the LTI tools (modes with damping and
frequency, controllability/observability ranks, LQR, gain comparison) are
:mod:`controllers.lti`'s; the files are written by :mod:`qualification.analysis_report`. This
module is the command's entry point: it checks the options, runs the case and writes the report.

Outputs (``--out``, default ``artifacts/analysis/<case>/``): ``summary.json`` (schema
``flight-diagrams-analysis-v1``), ``poles.png`` and ``summary.md``. Exit codes: 0, 1 when the
shipped closed loop is unstable, 2 on usage errors (from the CLI).
"""

from __future__ import annotations

import inspect
import math
import sys
import time
from pathlib import Path

from vehicles import registry

from . import analysis_report as report

OPTIONS = {"roa_samples": "--roa-samples", "roa_sos": "--roa-sos", "airspeed_m_s": "--airspeed"}
"""Each option by its keyword and its command-line spelling."""


def cases() -> dict[str, str]:
    """Every analysis case, ``<vehicle>-<case>``, and the entry point that runs it."""
    return {f"{v.name}-{case}": target for v in registry.vehicles().values() for case, target in v.analyses.items()}


def run(case: str, out=None, airspeed_m_s: float | None = None, roa_samples: int | None = None,
        roa_sos: str | None = None, *, stream=None) -> int:
    """Analyse ``case``, write ``summary.json``, ``poles.png`` and ``summary.md`` into ``out``; 0, or 1 if unstable.

    ``roa_sos`` (rdd2-hover): ``"fast"`` (the default), ``"drake"`` (Drake's ``RegionOfAttraction``
    itself: minutes) or ``"off"``. Usage errors (unknown case, an option that does not apply, a
    folder that is a file, an airspeed that cannot be trimmed) raise ``ValueError`` before
    anything is written.
    """
    stream = stream or sys.stdout
    known = cases()
    if case not in known:
        raise ValueError(f"unknown case {case!r}; choose one of {', '.join(known)}")
    analysis = registry.resolve(known[case])
    accepted = inspect.signature(analysis).parameters
    given = {"roa_samples": roa_samples, "roa_sos": roa_sos, "airspeed_m_s": airspeed_m_s}
    for key, value in given.items():
        if value is not None and key not in accepted:
            users = [c for c, target in known.items() if key in inspect.signature(registry.resolve(target)).parameters]
            raise ValueError(f"{OPTIONS[key]} applies to {', '.join(users) or 'no case'} only")
    if roa_sos not in (None, "fast", "drake", "off"):
        raise ValueError(f"--roa-sos must be fast, drake or off, got {roa_sos!r}")
    if roa_samples is not None and (isinstance(roa_samples, bool) or int(roa_samples) != roa_samples
                                    or roa_samples < 1):
        raise ValueError(f"--roa-samples must be an integer >= 1, got {roa_samples!r}")
    if airspeed_m_s is not None and not (isinstance(airspeed_m_s, (int, float)) and math.isfinite(airspeed_m_s)
                                         and airspeed_m_s > 0):
        raise ValueError(f"--airspeed must be a finite airspeed > 0 m/s, got {airspeed_m_s!r}")
    out = Path(f"artifacts/analysis/{case}" if out is None else out).expanduser()
    if out.exists() and not out.is_dir():
        raise ValueError(f"output folder {out} exists and is not a folder")
    t0 = time.perf_counter()
    options = {k: v for k, v in given.items() if v is not None}
    if "roa_sos" in options:
        options["roa_sos"] = {"fast": "fast", "drake": "drake", "off": None}[roa_sos]
    if "roa_samples" in options:
        options["roa_samples"] = int(roa_samples)
    if "airspeed_m_s" in options:
        options["airspeed_m_s"] = float(airspeed_m_s)
    summary, series = analysis(**options)
    title = summary.get("title", case)
    summary["timings_s"]["total_s"] = time.perf_counter() - t0
    summary["exit_code"] = 0 if summary["stable"] else 1
    for path in report.write(out, summary, series, title):
        print(f"wrote {path}", file=stream)
    slowest = report.eigenvalue_text(summary["closed_loop"]["slowest"])
    print(f"{case}: shipped closed loop {'stable' if summary['stable'] else 'UNSTABLE'}, slowest "
          f"{slowest} 1/s (analysis took {summary['timings_s']['total_s']:.2f} s)", file=stream)
    return summary["exit_code"]
