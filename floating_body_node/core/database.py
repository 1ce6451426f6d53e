"""
The hydrodynamic database: the ``.npz`` file that the precompute writes and everything else reads.

A database holds, for the ``N = 6 + N_gen`` modes of :mod:`.conventions`, the
generalized mass and restoring and the BEM coefficients.  It is an ``.npz``
archive read with ``allow_pickle=False`` (a data file must never run code).
Keys (shapes with ``n_omega`` frequencies and ``n_heading`` headings):

===================== ============================= =====================================
key                   shape, dtype                  meaning [unit]
===================== ============================= =====================================
dof_names             (N,) str                      mode names, in order
omega                 (n_omega,) float              wave frequencies, increasing [rad/s]
heading_deg           (n_heading,) float            wave headings, increasing in [0, 360)
mass                  (N, N) float                  generalized mass, eq. (6) [SI]
stiffness             (N, N) float                  restoring C^hs + C^g, eqs. (17)-(18),
                                                    plus [K] of eq. (5) for flexible modes
added_mass            (n_omega, N, N) float         A(omega) [influenced, radiating]
radiation_damping     (n_omega, N, N) float         B(omega)
added_mass_inf        (N, N) float                  A at infinite frequency
excitation            (n_omega, n_heading, N) cplx  FK + diffraction per metre of wave
                                                    amplitude, phase at the origin
froude_krylov         (n_omega, n_heading, N) cplx  the Froude-Krylov part alone
wetted_dof            (N,) bool                     modes with hydrodynamic coefficients;
                                                    A, B, F are zero on the others
rho, g, water_depth   () float                      [kg/m^3], [m/s^2], [m] (inf = deep)
case_*, bem_*, ...    metadata                      case parameters, mesh sizes,
                                                    capytaine_version, format_version
===================== ============================= =====================================

A case with a structure also has the sectional hydrodynamics of
:mod:`.sectional` (``n_section`` sections, the 5 loads of
``sectional.LOAD_NAMES``, over the ``section_dof_names`` modes; optional keys):

========================== ======================================== ================================
key                        shape, dtype                             meaning [unit]
========================== ======================================== ================================
section_x                  (n_section,) float                       section abscissae [m]
section_dof_names          (N,) str                                 radiating modes of the arrays
section_added_mass         (n_omega, n_section, 5, N) float         aft panels' A^s [load, radiating]
section_radiation_damping  (n_omega, n_section, 5, N) float         B^s
section_added_mass_inf     (n_section, 5, N) float                  A^s at infinite frequency
section_excitation         (n_omega, n_heading, n_section, 5) cplx  F^s, FK + diffraction, aft panels
section_froude_krylov      (n_omega, n_heading, n_section, 5) cplx  its Froude-Krylov part
========================== ======================================== ================================
"""

from __future__ import annotations

import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .errors import DatabaseError

__all__ = ["HydroDatabase", "load_database"]

FORMAT_VERSION = 1

_REQUIRED = ("dof_names", "omega", "heading_deg", "mass", "stiffness", "added_mass",
             "radiation_damping", "added_mass_inf", "excitation", "rho", "g", "water_depth")


@dataclass
class HydroDatabase:
    """In-memory hydrodynamic database; see the module docstring for the meaning of each field."""

    dof_names: list[str]
    omega: np.ndarray
    heading_deg: np.ndarray
    mass: np.ndarray
    stiffness: np.ndarray
    added_mass: np.ndarray
    radiation_damping: np.ndarray
    added_mass_inf: np.ndarray
    excitation: np.ndarray
    rho: float
    g: float
    water_depth: float
    wetted_dof: np.ndarray | None = None
    froude_krylov: np.ndarray | None = None
    metadata: dict[str, Any] = field(default_factory=dict)
    source: str = "<memory>"

    def __post_init__(self) -> None:
        if self.wetted_dof is None:
            self.wetted_dof = np.array([i < 6 for i in range(len(self.dof_names))])
        validate(self)

    @property
    def n_dof(self) -> int:
        """Return the number of modes N."""
        return len(self.dof_names)

    def index(self, name: str) -> int:
        """Position of the mode called ``name``."""
        try:
            return self.dof_names.index(name)
        except ValueError:
            raise DatabaseError(f"{self.source}: no mode named {name!r}; the modes are "
                                f"{', '.join(self.dof_names)}") from None

    def subset(self, names: list[str]) -> "HydroDatabase":
        """Restrict the database to the modes ``names`` (e.g. the rigid ones: the payload fixed)."""
        idx = [self.index(n) for n in names]
        ix = np.ix_(idx, idx)
        return HydroDatabase(
            list(names), self.omega, self.heading_deg, self.mass[ix], self.stiffness[ix],
            self.added_mass[:, idx][:, :, idx], self.radiation_damping[:, idx][:, :, idx],
            self.added_mass_inf[ix], self.excitation[..., idx], self.rho, self.g, self.water_depth,
            self.wetted_dof[idx], None if self.froude_krylov is None else self.froude_krylov[..., idx],
            dict(self.metadata), self.source)

    def excitation_at_heading(self, heading_deg: float) -> np.ndarray:
        """
        Excitation (n_omega, N) at ``heading_deg``, linear in the complex amplitude between headings.

        The headings are periodic in 360 deg.
        """
        h = np.asarray(self.heading_deg, dtype=float)
        beta = float(heading_deg) % 360.0
        hh = np.concatenate([h, [h[0] + 360.0]])
        ff = np.concatenate([self.excitation, self.excitation[:, :1]], axis=1)
        k = int(np.searchsorted(hh, beta, side="right") - 1)
        k = min(max(k, 0), len(h) - 1)
        if np.isclose(hh[k], beta):
            return ff[:, k].copy()
        w = (beta - hh[k]) / (hh[k + 1] - hh[k])
        return (1.0 - w) * ff[:, k] + w * ff[:, k + 1]

    def to_arrays(self) -> dict[str, np.ndarray]:
        """Every key of the file, as numpy arrays (no Python objects)."""
        arrays: dict[str, Any] = {
            "format_version": np.int64(FORMAT_VERSION),
            "dof_names": np.array(self.dof_names, dtype=str),
            "omega": self.omega, "heading_deg": self.heading_deg,
            "mass": self.mass, "stiffness": self.stiffness,
            "added_mass": self.added_mass, "radiation_damping": self.radiation_damping,
            "added_mass_inf": self.added_mass_inf, "excitation": self.excitation,
            "wetted_dof": np.asarray(self.wetted_dof, dtype=bool),
            "rho": np.float64(self.rho), "g": np.float64(self.g),
            "water_depth": np.float64(self.water_depth),
        }
        if self.froude_krylov is not None:
            arrays["froude_krylov"] = self.froude_krylov
        for key, value in self.metadata.items():
            arrays[key] = np.asarray(value)
        return arrays

    def save(self, path: str | Path) -> None:
        """Write the database to ``path`` (``.npz``, compressed)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(path, **self.to_arrays())


def _fail(source: str, key: str, message: str) -> DatabaseError:
    return DatabaseError(f"{source}: key '{key}': {message}")


def _shape(db: HydroDatabase, key: str, value: np.ndarray, expected: tuple[int, ...], what: str) -> None:
    if value.shape != expected:
        raise _fail(db.source, key, f"expected shape {expected} ({what}), found {value.shape}")


def _positive_definite(matrix: np.ndarray) -> bool:
    try:
        np.linalg.cholesky(0.5 * (matrix + matrix.T))
        return True
    except np.linalg.LinAlgError:
        return False


def validate(db: HydroDatabase) -> None:
    """Check shapes, finiteness, symmetry and definiteness; raise :class:`DatabaseError` saying what to fix."""
    src = db.source
    n = len(db.dof_names)
    if n < 6:
        raise _fail(src, "dof_names", f"expected at least the 6 rigid modes, found {n}: {db.dof_names}")
    if len(set(db.dof_names)) != n:
        raise _fail(src, "dof_names", f"mode names must be unique, found {db.dof_names}")
    omega = np.asarray(db.omega)
    if omega.ndim != 1 or len(omega) < 2:
        raise _fail(src, "omega", f"expected a 1-D array of at least 2 frequencies, found shape {omega.shape}")
    if not np.all(np.isfinite(omega)) or np.any(omega <= 0) or np.any(np.diff(omega) <= 0):
        raise _fail(src, "omega", "frequencies must be finite, positive and strictly increasing [rad/s]")
    heading = np.asarray(db.heading_deg)
    if heading.ndim != 1 or len(heading) < 1:
        raise _fail(src, "heading_deg", f"expected a 1-D array of headings, found shape {heading.shape}")
    if (not np.all(np.isfinite(heading)) or np.any(heading < 0) or np.any(heading >= 360)
            or np.any(np.diff(heading) <= 0)):
        raise _fail(src, "heading_deg", "headings must be strictly increasing degrees in [0, 360)")
    n_om, n_hd = len(omega), len(heading)
    _shape(db, "mass", db.mass, (n, n), "N x N modes")
    _shape(db, "stiffness", db.stiffness, (n, n), "N x N modes")
    _shape(db, "added_mass", db.added_mass, (n_om, n, n), "n_omega x N x N")
    _shape(db, "radiation_damping", db.radiation_damping, (n_om, n, n), "n_omega x N x N")
    _shape(db, "added_mass_inf", db.added_mass_inf, (n, n), "N x N modes")
    _shape(db, "excitation", db.excitation, (n_om, n_hd, n), "n_omega x n_heading x N")
    _shape(db, "wetted_dof", np.asarray(db.wetted_dof), (n,), "one flag per mode")
    if db.froude_krylov is not None:
        _shape(db, "froude_krylov", db.froude_krylov, (n_om, n_hd, n), "n_omega x n_heading x N")
    for key in ("mass", "stiffness", "added_mass", "radiation_damping", "added_mass_inf", "excitation"):
        value = np.asarray(getattr(db, key))
        if not np.issubdtype(value.dtype, np.number):
            raise _fail(src, key, f"expected numbers, found dtype {value.dtype}")
        bad = ~np.isfinite(value)
        if bad.any():
            where = tuple(int(i) for i in np.argwhere(bad)[0])
            raise _fail(src, key, f"{int(bad.sum())} non-finite values (NaN or inf), the first at index "
                        f"{where}; re-run the precompute")
    if not np.iscomplexobj(db.excitation) and np.any(db.excitation != 0):
        raise _fail(src, "excitation", "expected complex amplitudes (real and imaginary parts), found real")
    for key in ("rho", "g"):
        value = getattr(db, key)
        if not (np.isfinite(value) and value > 0):
            raise _fail(src, key, f"expected a finite positive number, found {value}")
    if not db.water_depth > 0:
        raise _fail(src, "water_depth", f"expected a positive depth or inf, found {db.water_depth}")
    scale = np.max(np.abs(db.mass))
    if np.max(np.abs(db.mass - db.mass.T)) > 1e-9 * scale:
        raise _fail(src, "mass", "the generalized mass must be symmetric")
    if not _positive_definite(db.mass):
        raise _fail(src, "mass", "the generalized mass must be positive definite (check the payload mass, "
                    "the radii of gyration and the mode shapes)")
    if not _positive_definite(db.mass + db.added_mass_inf):
        raise _fail(src, "added_mass_inf", "M + A_inf must be positive definite; the infinite-frequency "
                    "added mass is wrong (re-run the precompute)")
    dry = ~np.asarray(db.wetted_dof, dtype=bool)
    if dry.any():
        for key in ("added_mass", "radiation_damping"):
            arr = getattr(db, key)
            if np.any(arr[:, dry, :] != 0) or np.any(arr[:, :, dry] != 0):
                raise _fail(src, key, "must be zero on the rows and columns of the modes without wetted "
                            f"surface ({', '.join(np.array(db.dof_names)[dry])})")
        if np.any(db.excitation[..., dry] != 0):
            raise _fail(src, "excitation", "must be zero for the modes without wetted surface")


def load_database(path: str | Path) -> HydroDatabase:
    """Read and validate a database file; raise :class:`DatabaseError` saying what is wrong."""
    path = Path(path)
    src = str(path)
    if not path.is_file():
        raise DatabaseError(f"{src}: database file not found; run 'floating-body precompute CASE.yaml "
                            f"--output {path.name}' or give the path of an existing database")
    with open(path, "rb") as stream:
        magic = stream.read(4)
    if magic != b"PK\x03\x04":
        raise DatabaseError(f"{src}: not a readable .npz database (it does not start like a zip archive); "
                            "give the .npz written by 'floating-body precompute'")
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {key: data[key] for key in data.files}
    except (zipfile.BadZipFile, EOFError, OSError) as exc:
        raise DatabaseError(f"{src}: not a readable .npz database (truncated or not an npz archive: {exc})") \
            from None
    except ValueError as exc:
        raise DatabaseError(f"{src}: refused: the file holds Python objects, which a database must not "
                            f"({exc}); re-create it with 'floating-body precompute'") from None
    missing = [key for key in _REQUIRED if key not in arrays]
    if missing:
        raise DatabaseError(f"{src}: missing keys {', '.join(missing)}; re-create it with "
                            "'floating-body precompute'")
    names = arrays.pop("dof_names")
    if names.dtype.kind != "U":
        raise _fail(src, "dof_names", f"expected strings, found dtype {names.dtype}")
    scalars = {}
    for key in ("rho", "g", "water_depth"):
        value = arrays.pop(key)
        if value.shape != () or not np.issubdtype(value.dtype, np.number):
            raise _fail(src, key, f"expected a number, found an array of shape {value.shape}, dtype {value.dtype}")
        scalars[key] = float(value)
    core = {key: arrays.pop(key) for key in ("omega", "heading_deg", "mass", "stiffness", "added_mass",
                                             "radiation_damping", "added_mass_inf", "excitation")}
    for key, value in core.items():
        if not np.issubdtype(value.dtype, np.number):
            raise _fail(src, key, f"expected numbers, found dtype {value.dtype}")
    wetted = arrays.pop("wetted_dof", None)
    fk = arrays.pop("froude_krylov", None)
    version = int(arrays.get("format_version", FORMAT_VERSION))
    if version > FORMAT_VERSION:
        raise _fail(src, "format_version", f"written by a newer floating_body_node (format {version}); "
                    f"this one reads format {FORMAT_VERSION}: upgrade the package")
    return HydroDatabase(dof_names=[str(s) for s in names], wetted_dof=wetted, froude_krylov=fk,
                         metadata=arrays, source=src, **core, **scalars)
