"""Where the rest of quadgrasp is: the repository, its build, the executables, the models.

The orchestrator runs from a source checkout (pip install -e orchestrator); the generated
message types (`import quadgrasp`) live in the build tree and are put on sys.path here when
they are not importable already. QG_BUILD_DIR overrides the build folder (default <repo>/build).
"""
from __future__ import annotations

import os
import sys

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))


class SetupError(RuntimeError):
    """Something the orchestrator needs is missing (not built, not installed)."""


def build_dir():
    return os.path.abspath(os.environ.get("QG_BUILD_DIR", os.path.join(REPO, "build")))


def models_dir():
    return os.path.join(REPO, "models")


def privbus():
    return os.path.join(REPO, "scripts", "privbus")


def _exe(rel, what):
    p = os.path.join(build_dir(), rel)
    if not os.access(p, os.X_OK):
        raise SetupError(f"{what} not found at {p}: build the project first (scripts/setup, or "
                         "scripts/demo / scripts/test, which run it)")
    return p


def planner_exe():
    return _exe(os.path.join("plugin", "tools", "quadgrasp_planner"), "the planner daemon")


def sim_exe():
    return _exe(os.path.join("sim", "quadgrasp_sim"), "the simulator")


def ensure_message_types():
    """Make `import quadgrasp` (the generated LCM types) and `import qgbus` work."""
    try:
        import quadgrasp  # noqa: F401
        if hasattr(quadgrasp, "execute_request"):
            import qgbus  # noqa: F401
            return
    except ImportError:
        pass
    d = os.path.join(build_dir(), "lcmtypes", "python")
    if not os.path.isdir(os.path.join(d, "quadgrasp")):
        raise SetupError(f"the generated message types are not in {d}: build the project first "
                         "(scripts/setup)")
    sys.path.insert(0, d)
    for m in [k for k in sys.modules if k == "quadgrasp" or k.startswith("quadgrasp.")]:
        del sys.modules[m]
    import quadgrasp  # noqa: F401,F811
    import qgbus  # noqa: F401
