"""
A cache of fitted radiation models, keyed by the database's fit data and the fit's settings.

:func:`fitted_radiation` is :func:`.fit.fit_database` with a memory: it
returns the model stored for the same key if there is one, else fits and
stores it.  The fit takes seconds at every start of the node; a load takes
milliseconds, and gives back exactly the arrays that the fit made.

The key (:func:`cache_key`) is the SHA-256 of what the fit's result depends on:

* the database arrays the fit reads (``omega``, ``added_mass``,
  ``radiation_damping``, ``added_mass_inf``, ``wetted_dof``, ``mass``,
  ``stiffness``), each with its dtype and shape; a change to another key of
  the database (the excitation, the metadata) keeps the fit;
* the arguments of :func:`.fit.fit_database` (``order``,
  ``consistent_added_mass_inf``) and every field of its
  :class:`.options.RadiationFitOptions`;
* the code that fits: the source of this package's modules, and the versions
  of numpy and scipy and the machine type (the arithmetic may differ between
  them);
* :data:`FORMAT_VERSION`, the layout of an entry.

Where (:func:`cache_directory`): ``$FLOATING_BODY_CACHE`` if set, else
``$XDG_CACHE_HOME/floating_body_node``, else ``~/.cache/floating_body_node``.
An entry is one ``.npz`` of plain arrays (read with ``allow_pickle=False``),
written to a temporary file in the same directory and renamed over the entry
(so a reader never sees half of one, and two nodes starting together both
leave a whole entry).  An entry that cannot be read, is of another format or
another key, or is inconsistent, is ignored with a :class:`RadiationCacheWarning`
and the model is fitted anew; a cache that cannot be written costs only the
warning.  Neither stops the caller.

Layout of an entry (``n_r`` states, ``N`` modes, ``n_c`` couplings, in the
order of :class:`.state_space.RadiationStateSpace`):

==================== =================== ===========================================
key                  shape, dtype        meaning
==================== =================== ===========================================
format_version       () int              :data:`FORMAT_VERSION`
key                  () str              :func:`cache_key` of the entry
a, b, c              (n_r, n_r), (n_r,   the system matrices
                     N), (N, n_r) float
added_mass_inf       (N, N) float        the ``A_inf`` that goes with the kernel
                                         (absent if the model has none)
coupling_ij          (n_c, 2) int        influenced and radiating mode
coupling_order       (n_c,) int          number of poles
coupling_r2          (n_c, 6) float      the R^2 of :data:`_R2_FIELDS`, in order
coupling_repaired    (n_c,) bool         ``passivity_repaired``
poles, poles_count   (sum,) complex,     every coupling's poles, one after the
                     (n_c,) int          other, and how many each has
excluded,            (sum,) float,       the same for ``omega_excluded`` [rad/s]
excluded_count       (n_c,) int
==================== =================== ===========================================
"""

from __future__ import annotations

import hashlib
import os
import platform
import tempfile
import warnings
from dataclasses import fields
from pathlib import Path

import numpy as np
import scipy

from .options import DEFAULT_OPTIONS, RadiationFitOptions
from .state_space import CouplingFit, RadiationStateSpace

__all__ = ["CACHE_ENV", "FORMAT_VERSION", "RadiationCacheWarning", "cache_directory", "cache_key", "cache_path",
           "fitted_radiation", "load_radiation", "save_radiation"]

#: The environment variable that names the cache directory.
CACHE_ENV = "FLOATING_BODY_CACHE"
#: The layout of an entry (the module docstring); an entry of another version is not read.
FORMAT_VERSION = 1

# the database arrays that fit_database reads
_FIT_INPUTS = ("omega", "added_mass", "radiation_damping", "added_mass_inf", "wetted_dof", "mass", "stiffness")
# the float fields of CouplingFit, in the order of the columns of coupling_r2
_R2_FIELDS = ("r2_kernel", "r2_added_mass", "r2_damping", "r2_added_mass_all", "r2_damping_all", "r2_kernel_tail")
_source_digest: str | None = None


class RadiationCacheWarning(RuntimeWarning):
    """A cache entry was ignored (the model is fitted anew) or could not be written."""


def cache_directory() -> Path:
    """
    Return the directory of the cache (it need not exist yet).

    ``$FLOATING_BODY_CACHE`` if set and not empty, else
    ``$XDG_CACHE_HOME/floating_body_node``, else ``~/.cache/floating_body_node``.
    """
    explicit = os.environ.get(CACHE_ENV)
    if explicit:
        return Path(explicit).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base).expanduser() / "floating_body_node"


def _code_digest() -> str:
    """Return the SHA-256 of the source of this package's modules (computed once per process)."""
    global _source_digest
    if _source_digest is None:
        h = hashlib.sha256()
        for path in sorted(Path(__file__).resolve().parent.glob("*.py")):
            h.update(path.name.encode())
            h.update(path.read_bytes())
        _source_digest = h.hexdigest()
    return _source_digest


def cache_key(db, *, order: int = 8, consistent_added_mass_inf: bool = True,
              options: RadiationFitOptions = DEFAULT_OPTIONS) -> str:
    """
    Return the key of the fit of ``db`` with these settings (64 hex digits; the module docstring).

    Parameters
    ----------
    db : HydroDatabase
        The database (:class:`~floating_body_node.core.database.HydroDatabase`).
    order, consistent_added_mass_inf, options
        The arguments of :func:`.fit.fit_database`.

    Returns
    -------
    str
        The SHA-256 of the fit's inputs, settings and code, in hex.

    """
    h = hashlib.sha256()

    def add(label: str, value: str | bytes) -> None:
        data = value.encode() if isinstance(value, str) else value
        h.update(f"{label}:{len(data)}:".encode())
        h.update(data)

    add("format", str(FORMAT_VERSION))
    for name in _FIT_INPUTS:
        arr = np.ascontiguousarray(getattr(db, name))
        add(name, f"{arr.dtype.str}{arr.shape}")
        add(name, arr.tobytes())
    add("order", repr(int(order)))
    add("consistent_added_mass_inf", repr(bool(consistent_added_mass_inf)))
    for f in fields(options):
        add(f"options.{f.name}", repr(getattr(options, f.name)))
    add("code", _code_digest())
    add("numpy", np.__version__)
    add("scipy", scipy.__version__)
    add("machine", platform.machine())
    return h.hexdigest()


def cache_path(key: str, path_hint: str | os.PathLike | None = None, directory: Path | None = None) -> Path:
    """
    Return the file of the entry of ``key`` in ``directory`` (default :func:`cache_directory`).

    The name starts with the stem of ``path_hint`` (the database file), for a reader of the directory.
    """
    stem = Path(path_hint).stem if path_hint else "database"
    stem = "".join(ch if ch.isalnum() or ch in "-_." else "_" for ch in stem) or "database"
    return (cache_directory() if directory is None else Path(directory)) / f"{stem}-radiation-{key[:32]}.npz"


def save_radiation(model: RadiationStateSpace, path: str | os.PathLike, key: str) -> None:
    """
    Write ``model`` to ``path`` as an entry of ``key``, atomically (a temporary file, then a rename).

    Raises
    ------
    OSError
        If the directory cannot be made or the file cannot be written (then
        no temporary file is left).

    """
    path = Path(path)
    couplings = model.couplings
    arrays = {
        "format_version": np.int64(FORMAT_VERSION), "key": np.array(key),
        "a": model.a, "b": model.b, "c": model.c,
        "coupling_ij": np.array([(f.i, f.j) for f in couplings], dtype=np.int64).reshape(-1, 2),
        "coupling_order": np.array([f.order for f in couplings], dtype=np.int64),
        "coupling_r2": np.array([[getattr(f, name) for name in _R2_FIELDS] for f in couplings],
                                dtype=float).reshape(-1, len(_R2_FIELDS)),
        "coupling_repaired": np.array([f.passivity_repaired for f in couplings], dtype=bool),
        "poles": np.concatenate([np.asarray(f.poles, dtype=complex) for f in couplings] or [np.zeros(0, complex)]),
        "poles_count": np.array([np.size(f.poles) for f in couplings], dtype=np.int64),
        "excluded": np.concatenate([np.asarray(f.omega_excluded, dtype=float) for f in couplings]
                                   or [np.zeros(0)]),
        "excluded_count": np.array([np.size(f.omega_excluded) for f in couplings], dtype=np.int64),
    }
    if model.added_mass_inf is not None:
        arrays["added_mass_inf"] = model.added_mass_inf
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as stream:
            np.savez(stream, **arrays)
            stream.flush()
            os.fsync(stream.fileno())
        os.chmod(temporary, 0o644)                # mkstemp's 0600 would hide a shared cache from other users
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


class _BadEntry(Exception):
    """An entry that is not one of this key and format (the message says why)."""


def load_radiation(path: str | os.PathLike, key: str) -> RadiationStateSpace:
    """
    Read the entry of ``key`` at ``path``.

    Raises
    ------
    FileNotFoundError
        If there is no entry at ``path``.
    ValueError
        If the file is not a readable entry of this format and key, or is
        inconsistent (the message says which).

    """
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {name: data[name] for name in data.files}
    except FileNotFoundError:
        raise
    except Exception as exc:  # noqa: BLE001 - zipfile, zlib, numpy's format: whatever a damaged file raises
        raise ValueError(f"not a readable .npz ({type(exc).__name__}: {exc})") from None
    try:
        return _model_of(arrays, key)
    except _BadEntry as exc:
        raise ValueError(str(exc)) from None
    except Exception as exc:  # noqa: BLE001 - a missing key, a wrong dtype or shape: a damaged entry
        raise ValueError(f"inconsistent entry ({type(exc).__name__}: {exc})") from None


def _model_of(arrays: dict[str, np.ndarray], key: str) -> RadiationStateSpace:
    """Return the model of an entry's arrays, after checking its format, key and shapes."""
    version = int(arrays["format_version"])
    if version != FORMAT_VERSION:
        raise _BadEntry(f"format version {version}, this package reads {FORMAT_VERSION}")
    if str(arrays["key"]) != key:
        raise _BadEntry("written for another database or other fit settings (its key differs)")
    a, b, c = (np.asarray(arrays[name], dtype=float) for name in ("a", "b", "c"))
    n_r, n_dof = b.shape
    ij, order = arrays["coupling_ij"].astype(int), arrays["coupling_order"].astype(int)
    r2, repaired = arrays["coupling_r2"].astype(float), arrays["coupling_repaired"].astype(bool)
    poles, excluded = arrays["poles"].astype(complex), arrays["excluded"].astype(float)
    poles_count, excluded_count = arrays["poles_count"].astype(int), arrays["excluded_count"].astype(int)
    n_c = order.size
    inf = arrays.get("added_mass_inf")
    if (a.shape != (n_r, n_r) or c.shape != (n_dof, n_r) or ij.shape != (n_c, 2) or r2.shape != (n_c, len(_R2_FIELDS))
            or any(arr.shape != (n_c,) for arr in (repaired, poles_count, excluded_count))
            or int(order.sum()) != n_r or int(poles_count.sum()) != poles.size
            or int(excluded_count.sum()) != excluded.size or np.any(ij < 0) or np.any(ij >= n_dof)
            or (inf is not None and inf.shape != (n_dof, n_dof))):
        raise _BadEntry("inconsistent shapes")
    pole_ends, excluded_ends = np.cumsum(poles_count), np.cumsum(excluded_count)
    couplings = tuple(
        CouplingFit(i=int(ij[k, 0]), j=int(ij[k, 1]), order=int(order[k]),
                    poles=poles[pole_ends[k] - poles_count[k]:pole_ends[k]],
                    passivity_repaired=bool(repaired[k]),
                    omega_excluded=excluded[excluded_ends[k] - excluded_count[k]:excluded_ends[k]],
                    **{name: float(r2[k, col]) for col, name in enumerate(_R2_FIELDS)})
        for k in range(n_c))
    return RadiationStateSpace(a=a, b=b, c=c, couplings=couplings,
                               added_mass_inf=None if inf is None else np.asarray(inf, dtype=float))


def fit_database(db, **options):
    """Call :func:`.fit.fit_database`, imported on a miss only (it needs scipy.optimize: 0.5 s at start-up)."""
    from .fit import fit_database as fit

    return fit(db, **options)


def fitted_radiation(db, path_hint: str | os.PathLike | None = None, *, order: int = 8,
                     consistent_added_mass_inf: bool = True,
                     options: RadiationFitOptions = DEFAULT_OPTIONS) -> RadiationStateSpace:
    """
    Return :func:`.fit.fit_database` of ``db``, from the cache if it holds it, else fitted and stored there.

    Parameters
    ----------
    db : HydroDatabase
        The database (:class:`~floating_body_node.core.database.HydroDatabase`).
    path_hint : path or None
        The database's file, whose stem names the entry (default: ``db.source``);
        the entry's key is the content's, wherever the file is.
    order, consistent_added_mass_inf, options
        The arguments of :func:`.fit.fit_database`.

    Returns
    -------
    RadiationStateSpace
        The fit, equal array for array to a fresh :func:`.fit.fit_database`.

    Warns
    -----
    RadiationCacheWarning
        If an entry of this key was there but could not be used (it is then
        replaced), or the new entry could not be written.

    """
    key = cache_key(db, order=order, consistent_added_mass_inf=consistent_added_mass_inf, options=options)
    path = cache_path(key, path_hint if path_hint is not None else getattr(db, "source", None))
    if path.is_file():
        try:
            return load_radiation(path, key)
        except FileNotFoundError:
            pass                                  # removed meanwhile: a miss
        except (OSError, ValueError) as exc:
            warnings.warn(f"radiation cache entry {path} ignored, fitting anew: {exc}", RadiationCacheWarning,
                          stacklevel=2)
    model = fit_database(db, order=order, consistent_added_mass_inf=consistent_added_mass_inf, options=options)
    try:
        save_radiation(model, path, key)
    except OSError as exc:
        warnings.warn(f"radiation cache: cannot write {path} ({exc}); the next start fits again (set "
                      f"{CACHE_ENV} to a writable directory)", RadiationCacheWarning, stacklevel=2)
    return model
