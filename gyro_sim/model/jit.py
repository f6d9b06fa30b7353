"""
Compilation of the hot model functions with numba, when it is installed.

The model functions are plain scalar Python; :func:`jit` compiles them with ``numba.njit``
(nopython, cached, strict IEEE arithmetic) so that the integrators' inner loops run at machine
speed. Without numba, or with the standard ``NUMBA_DISABLE_JIT=1``, the same source runs as
Python: that is the reference path, and the tests compare the two. :func:`compiled` tells
which path runs. The compiled code is cached on disk in a folder per content of this
package's sources (:func:`cache_dir`), unless ``NUMBA_CACHE_DIR`` is set, and shared by every
copy of those sources (a clone and its colcon install tree: :class:`ModelCacheLocator`). Why
and what it costs: ``docs/performance.md``.
"""

from collections.abc import Callable
from functools import lru_cache
import hashlib
import os
from pathlib import Path
import sys
from typing import TypeVar

F = TypeVar('F', bound=Callable)


@lru_cache(maxsize=1)
def source_digest() -> str:
    """
    Return the SHA-256 of this package's sources (``gyro_sim/model/*.py``), hex: the code version.

    Keys every on-disk cache of the model (the numba kernels here, the set-up of
    :mod:`gyro_sim.model.setup_cache`): any edit of any model module changes it.
    """
    digest = hashlib.sha256()
    for path in sorted(Path(__file__).resolve().parent.glob('*.py')):
        digest.update(path.name.encode() + b'\0' + path.read_bytes())
    return digest.hexdigest()


def cache_base() -> Path:
    """Return the user's cache folder of gyro_sim (``$XDG_CACHE_HOME/gyro_sim``, ``~/.cache``)."""
    return Path(os.environ.get('XDG_CACHE_HOME') or Path.home() / '.cache') / 'gyro_sim'


def cache_dir() -> Path:
    """
    Return the numba cache folder for these sources: one per content of ``gyro_sim/model``.

    Numba keys a cached kernel by its own file only, not by the files whose functions it
    calls or inlines, so after an update of one module a kernel of another would load its
    stale compiled copy. A folder per content of all the model's sources cannot be stale.
    """
    return cache_base() / f'numba-{source_digest()[:16]}'


if 'NUMBA_CACHE_DIR' not in os.environ:
    os.environ['NUMBA_CACHE_DIR'] = str(cache_dir())
    if 'numba' in sys.modules:  # imported before us: read the environment again
        sys.modules['numba'].core.config.reload_config()
# ours, whether set here or inherited from a gyro_sim parent (a Dask worker, a node)
_OWN_CACHE = os.environ['NUMBA_CACHE_DIR'] == str(cache_dir())

try:
    import numba
    from numba.core import caching
except ImportError:  # pragma: no cover - numba is in the pinned requirements
    numba = None

MODEL_DIR = Path(__file__).resolve().parent


if numba is not None:
    class ModelCacheLocator(caching.UserProvidedCacheLocator):
        """
        Numba's cache locator for the model's kernels: ``cache_dir() / 'model'``, any tree.

        Numba's own keys the folder by the source file's path, so a clone's tree and its
        install tree compiled every kernel twice. The folder's name keys the content of all
        the model's sources and numba's stamp is each file's hash, so copies can share it.
        """

        def __init__(self, py_func, py_file):
            super().__init__(py_func, py_file)
            self._cache_path = os.path.join(numba.config.CACHE_DIR, 'model')

        @classmethod
        def from_function(cls, py_func, py_file):
            """Return the locator of a function of this tree's ``gyro_sim/model``, else None."""
            if Path(py_file).resolve().parent != MODEL_DIR:
                return None
            return super().from_function(py_func, py_file)

    if _OWN_CACHE and ModelCacheLocator not in caching.CacheImpl._locator_classes:
        caching.CacheImpl._locator_classes.insert(0, ModelCacheLocator)


def jit(func: F | None = None, *, inline: bool = False):
    """
    Compile ``func`` with numba (nopython, cached) if numba is available.

    Used bare (``@jit``) or with ``inline=True`` (``@jit(inline=True)``): then numba inlines
    the function's body into each compiled caller, so that a small helper taking arrays
    costs no call and no reference counting of its arguments in an inner loop. The
    arithmetic is the same either way.
    """
    def compile_(f: F) -> F:
        if numba is None:
            return f
        return numba.njit(cache=True, fastmath=False, inline='always' if inline else 'never')(f)

    return compile_ if func is None else compile_(func)


def compiled() -> bool:
    """Whether ``jit`` actually compiles (numba present and not disabled)."""
    if numba is None:
        return False
    return not numba.config.DISABLE_JIT
