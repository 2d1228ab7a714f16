"""Importing OpenSeesPy on a machine without a system BLAS.

The Linux wheel (``openseespylinux``) bundles ``liblapack.so.3`` but links it against
a ``libblas.so.3`` the dynamic loader must find. With Debian's ``libblas3`` installed
(scripts/bootstrap.sh installs it) the import just works; without it, the wheel's own
copy in ``openseespylinux/lib`` is loaded globally first, before the package itself
is imported (importing it first fails and poisons the import).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import importlib.util
from pathlib import Path
from types import ModuleType

from rastergen.errors import EnvironmentProblem


def load_opensees() -> ModuleType:
    """The ``openseespy.opensees`` module, or a message naming what is missing."""
    if ctypes.util.find_library("blas") is None:  # no system BLAS: the wheel's own copy
        spec = importlib.util.find_spec("openseespylinux")
        if spec is None or spec.origin is None:
            raise EnvironmentProblem("openseespy is not installed: pip install openseespy")
        blas = Path(spec.origin).parent / "lib" / "libblas.so.3"
        try:
            ctypes.CDLL(str(blas), mode=ctypes.RTLD_GLOBAL)
        except OSError as err:
            raise EnvironmentProblem(
                f"cannot load OpenSeesPy's BLAS ({err}); on Debian: apt-get install libblas3"
            ) from None
    try:
        import openseespy.opensees as ops
    except (ImportError, RuntimeError) as err:
        raise EnvironmentProblem(
            f"OpenSeesPy cannot load ({err}); on Debian install its BLAS and LAPACK: "
            "apt-get install libblas3 liblapack3"
        ) from None
    return ops
