"""The LCM message classes that lcm-gen generates from proto/lcm/*.lcm.

`make` writes them to build/gen/lcm/python/cblcm (they are build products, not sources, so
they are not part of the cbtools package); this module loads that package once, by path, as
the top-level module `cblcm` (the name its own files use), and re-exports its classes:

    from cbtools.lcm.lcmtypes import wbc_state, truth
    from cbtools.lcm import lcmtypes as cblcm       # cblcm.command, cblcm.push, ...

The checkout is found from this file (the tools are installed editable, `pip install -e
tools`); CB_ROOT overrides it.
"""

import importlib.util
import os
import sys

ROOT = os.environ.get("CB_ROOT") or os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
GEN_DIR = os.path.join(ROOT, "build", "gen", "lcm", "python", "cblcm")


def _load():
    if "cblcm" in sys.modules:
        return sys.modules["cblcm"]
    init = os.path.join(GEN_DIR, "__init__.py")
    if not os.path.exists(init):
        raise ImportError(f"{init} is missing: run `make` (lcm-gen builds the Python LCM types)")
    spec = importlib.util.spec_from_file_location("cblcm", init, submodule_search_locations=[GEN_DIR])
    mod = importlib.util.module_from_spec(spec)
    sys.modules["cblcm"] = mod
    try:
        spec.loader.exec_module(mod)
    except BaseException:
        del sys.modules["cblcm"]
        raise
    return mod


_pkg = _load()
__all__ = [k for k in dir(_pkg) if not k.startswith("_") and isinstance(getattr(_pkg, k), type)]
globals().update({k: getattr(_pkg, k) for k in __all__})
