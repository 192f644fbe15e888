"""Shared set-up for the Python tests of tests/python.

CTest sets PYTHONPATH (the generated `quadgrasp` package and `qgbus`) and QG_BUS_PROBE. Run by
hand, the tests look for them in a build folder: QG_BUILD_DIR, else the most recently built
<repo>/build*/ that has the generated package.
"""
import glob
import os
import sys

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))


def _build_dirs():
    if os.environ.get("QG_BUILD_DIR"):
        return [os.environ["QG_BUILD_DIR"]]
    found = [d for d in glob.glob(os.path.join(REPO, "build*"))
             if os.path.isfile(os.path.join(d, "lcmtypes", "python", "quadgrasp", "__init__.py"))]
    return sorted(found, key=lambda d: os.path.getmtime(
        os.path.join(d, "lcmtypes", "python", "quadgrasp", "__init__.py")), reverse=True)


try:
    import quadgrasp  # noqa: F401
    import qgbus  # noqa: F401
except ImportError:
    for d in _build_dirs():
        sys.path.insert(0, os.path.join(d, "lcmtypes", "python"))
        break
    try:
        import quadgrasp  # noqa: F401
        import qgbus  # noqa: F401
    except ImportError as e:
        raise ImportError(
            "the generated quadgrasp LCM types are not importable: build the project "
            "(cmake --build BUILD) and set PYTHONPATH=BUILD/lcmtypes/python, or QG_BUILD_DIR=BUILD"
        ) from e

if not os.environ.get("QG_BUS_PROBE"):
    for d in _build_dirs():
        p = os.path.join(d, "tests", "qg_bus_probe")
        if os.access(p, os.X_OK):
            os.environ["QG_BUS_PROBE"] = p
            break

PRIVBUS = os.path.join(REPO, "scripts", "privbus")
