"""
Where gyro_sim finds its installed data: shipped configurations, bags, message definitions.

One search for every install layout: the source checkout (an editable install imports the
package from it), then ``share/`` under each ``AMENT_PREFIX_PATH`` entry (a colcon install)
and under ``sys.prefix`` (a pip install). :func:`data_dir_candidates` and
:func:`find_data_dir` locate a data folder of gyro_sim (``config``, ``bags``),
:func:`share_dirs` the ``share`` folders of all installed packages (for ``.msg`` files),
:func:`config_path` turns a shipped configuration's bare name into its file and
:func:`load_config` reads it, :func:`load_device` reads a part's configuration or an
assembly of parts. No ROS module is imported; the model layer below
(:mod:`gyro_sim.model.params`) only ever receives a path.
"""

from collections.abc import Mapping
import os
from pathlib import Path
import sys

from gyro_sim.model.assembly import Assembly, assembly_from_dict, is_assembly
from gyro_sim.model.params import Config, config_from_dict, read_config, read_yaml

PACKAGE_NAME = 'gyro_sim'
#: The source checkout: the folder holding the ``gyro_sim`` package.
SOURCE_ROOT = Path(__file__).resolve().parents[1]


def install_prefixes(environ: Mapping[str, str] | None = None) -> list[Path]:
    """
    List the install prefixes searched, in order: ``AMENT_PREFIX_PATH``, then ``sys.prefix``.

    :param environ: the environment holding ``AMENT_PREFIX_PATH`` (default ``os.environ``)
    :returns: each prefix once, existing or not
    """
    environ = os.environ if environ is None else environ
    prefixes = [p for p in environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    prefixes.append(sys.prefix)
    return list(dict.fromkeys(Path(p) for p in prefixes))


def share_dirs(environ: Mapping[str, str] | None = None) -> list[Path]:
    """Return where installed packages' ``share`` directories are looked for, in order."""
    return [prefix / 'share' for prefix in install_prefixes(environ)]


def data_dir_candidates(name: str, environ: Mapping[str, str] | None = None) -> list[Path]:
    """
    List the places where the data folder ``name`` of gyro_sim may be, in search order.

    First the source checkout (the package is imported from it when installed editable), then
    ``share/gyro_sim/<name>`` under each ``AMENT_PREFIX_PATH`` entry (a colcon install) and
    under ``sys.prefix`` (a pip install); each place once.

    :param name: the folder: ``config`` or ``bags``
    :param environ: the environment holding ``AMENT_PREFIX_PATH`` (default ``os.environ``)
    :returns: the candidate directories, existing or not
    """
    candidates = [SOURCE_ROOT / name]
    candidates.extend(share / PACKAGE_NAME / name for share in share_dirs(environ))
    return list(dict.fromkeys(candidates))


def config_dir_candidates(environ: Mapping[str, str] | None = None) -> list[Path]:
    """List the places where the ``config/`` directory may be (:func:`data_dir_candidates`)."""
    return data_dir_candidates('config', environ)


def find_data_dir(name: str, environ: Mapping[str, str] | None = None) -> Path | None:
    """Return the first existing data folder ``name`` (:func:`data_dir_candidates`), or None."""
    for candidate in data_dir_candidates(name, environ):
        if candidate.is_dir():
            return candidate
    return None


def find_config_dir(environ: Mapping[str, str] | None = None) -> Path | None:
    """
    Return the first existing ``config/`` directory of gyro_sim, or None.

    :param environ: the environment holding ``AMENT_PREFIX_PATH`` (default ``os.environ``)
    :returns: see :func:`data_dir_candidates` for the search order
    """
    return find_data_dir('config', environ)


def config_dir(environ: Mapping[str, str] | None = None) -> Path:
    """
    Return the folder holding the shipped configurations (source tree or installed share/).

    The first existing candidate of :func:`config_dir_candidates`; when none exists, the
    source-tree one, so that a missing file is reported under a meaningful path.
    """
    found = find_config_dir(environ)
    return found if found is not None else config_dir_candidates(environ)[0]


def config_path(name_or_path: str | Path | None = None,
                environ: Mapping[str, str] | None = None) -> Path:
    """
    Return the file of a configuration: a path as given, a bare name as a shipped one.

    None means ``default``; a name without a suffix that is not an existing path means
    ``<config_dir>/<name>.yaml`` (:func:`config_dir`).
    """
    path = Path('default' if name_or_path is None else name_or_path)
    if not path.suffix and not path.exists():
        path = config_dir(environ) / f'{path.name}.yaml'
    return path


def load_config(name_or_path: str | Path | None = None) -> Config:
    """Read and validate a configuration: a YAML path, or the bare name of a shipped one."""
    return read_config(config_path(name_or_path))


def load_device(name_or_path: str | Path | None = None) -> Config | Assembly:
    """
    Read and validate a part's configuration or an assembly (its top-level ``assembly:``).

    An assembly's part ``config`` is a shipped name, or a path relative to the assembly file.
    """
    path = config_path(name_or_path)
    data = read_yaml(path, 'configuration')
    if not is_assembly(data):
        return config_from_dict(data, source=str(path))

    def part_config(reference: str) -> Config:
        part = Path(reference)
        if part.suffix and not part.is_absolute():
            part = path.parent / part
        return load_config(part)

    return assembly_from_dict(data, str(path), part_config)
