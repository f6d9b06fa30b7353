"""
The model's numba cache: one folder per content of the sources, shared by every copy of them.

A clone's tree and its colcon install tree hold the same sources at two paths; numba's own
locator keyed its folder by the path, so each tree compiled every kernel again
(:class:`gyro_sim.model.jit.ModelCacheLocator`).
"""

import os
from pathlib import Path
import shutil
import subprocess
import sys

import pytest

from gyro_sim.model import jit

REPO_ROOT = Path(__file__).resolve().parent.parent

# a small kernel compiled in a fresh process: its cache statistics and folder, its source; an
# editable install's finder (setuptools') would import the checkout's package instead
PROBE = """
import sys
sys.meta_path[:] = [f for f in sys.meta_path if not f.__module__.startswith('__editable__')]
import numpy as np
from gyro_sim.model import mat4
out = np.empty(4)
mat4.matvec(np.eye(4), np.arange(4.0), out)
stats = mat4.matvec.stats
print(sum(stats.cache_hits.values()), sum(stats.cache_misses.values()), stats.cache_path,
      mat4.__file__)
"""

pytestmark = pytest.mark.skipif(not jit.compiled(), reason='numba compiles nothing here')


def _tree(root: Path) -> Path:
    """Copy the package's ``gyro_sim/__init__.py``, ``errors.py`` and ``model/`` under root."""
    source = REPO_ROOT / 'gyro_sim'
    (root / 'gyro_sim').mkdir(parents=True)
    for name in ('__init__.py', 'errors.py'):
        shutil.copy(source / name, root / 'gyro_sim' / name)
    shutil.copytree(source / 'model', root / 'gyro_sim' / 'model',
                    ignore=shutil.ignore_patterns('__pycache__'))
    return root


def _probe(tree: Path, cache_home: Path, cache_dir: str | None = None) -> tuple[int, int, str]:
    """
    Run :data:`PROBE` on ``tree``'s package; its cache hits, misses and folder.

    ``cache_dir``: ``NUMBA_CACHE_DIR`` as a child of a gyro_sim process inherits it.
    """
    env = {k: v for k, v in os.environ.items() if k not in ('NUMBA_CACHE_DIR', 'PYTHONPATH')}
    env.update(XDG_CACHE_HOME=str(cache_home), PYTHONPATH=str(tree))
    if cache_dir is not None:
        env['NUMBA_CACHE_DIR'] = cache_dir
    done = subprocess.run([sys.executable, '-c', PROBE], cwd=tree, env=env, capture_output=True,
                          text=True, timeout=300, check=True)
    hits, misses, path, source = done.stdout.split()
    assert Path(source).is_relative_to(tree)
    return int(hits), int(misses), path


def test_a_second_tree_of_the_same_sources_loads_what_the_first_compiled(tmp_path):
    cache_home = tmp_path / 'cache'
    first = _probe(_tree(tmp_path / 'clone'), cache_home)
    second = _probe(_tree(tmp_path / 'install'), cache_home)
    assert first[:2] == (0, 1)  # compiled
    assert second[:2] == (1, 0)  # loaded from the first tree's compilation
    assert first[2] == second[2]
    assert Path(first[2]).parent.name == f'numba-{jit.source_digest()[:16]}'
    # a worker process inherits the folder in NUMBA_CACHE_DIR: it shares it too
    worker = _probe(_tree(tmp_path / 'worker'), cache_home, str(Path(first[2]).parent))
    assert worker == second


def test_a_cache_folder_of_the_users_own_keeps_numbas_locator(tmp_path):
    own = tmp_path / 'own'
    first = _probe(_tree(tmp_path / 'clone'), tmp_path / 'cache', str(own))
    assert first[:2] == (0, 1)
    assert Path(first[2]).parent == own and Path(first[2]).name != 'model'


def test_edited_sources_compile_in_a_folder_of_their_own(tmp_path):
    cache_home = tmp_path / 'cache'
    first = _probe(_tree(tmp_path / 'clone'), cache_home)
    edited = _tree(tmp_path / 'edited')
    with open(edited / 'gyro_sim' / 'model' / 'rotation.py', 'a') as f:
        f.write('# an edit elsewhere in the model\n')
    second = _probe(edited, cache_home)
    assert second[:2] == (0, 1)  # mat4.py is the same, but a kernel may inline the edit
    assert second[2] != first[2]


def test_functions_outside_the_model_keep_numbas_locator(tmp_path):
    source = tmp_path / 'elsewhere.py'
    source.write_text('def f():\n    return 1\n')
    assert jit.ModelCacheLocator.from_function(lambda: 1, str(source)) is None
    model_file = str(jit.MODEL_DIR / 'mat4.py')
    locator = jit.ModelCacheLocator.from_function(lambda: 1, model_file)
    assert Path(locator.get_cache_path()).name == 'model'
