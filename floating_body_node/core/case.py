"""
The case description read by the precompute: hull, mass, payload, BEM settings.

A case file is YAML (see ``config/crane_barge.yaml``).  All quantities are SI,
in the earth frame of :mod:`floating_body_node.core.conventions`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from .errors import CaseError

__all__ = ["BoxHull", "Payload", "BeamStructure", "BemSettings", "Case", "case_from_dict", "load_case"]


@dataclass(frozen=True)
class BoxHull:
    """A box-shaped hull, symmetric about x = 0 and y = 0, floating with its deck out of the water."""

    length: float
    beam: float
    draft: float

    @property
    def displaced_volume(self) -> float:
        """Submerged volume at rest [m^3]."""
        return self.length * self.beam * self.draft


@dataclass(frozen=True)
class Payload:
    """A point-mass payload hanging on a wire from the crane tip."""

    mass: float
    wire_length: float
    crane_tip: tuple[float, float, float]

    @property
    def position(self) -> np.ndarray:
        """Hanging position at rest, ``T - l k`` [m]."""
        tip = np.asarray(self.crane_tip, dtype=float)
        return tip - np.array([0.0, 0.0, self.wire_length])


@dataclass(frozen=True)
class BeamStructure:
    """The hull structure as a free-free beam along x (see :mod:`.flexible` for the modes it gives)."""

    length: float
    mass_per_length: float                  # uniform [kg/m]
    section_radii: tuple[float, float]      # (r_y, r_z): section radii of gyration about the beam axis [m]
    axis: tuple[float, float]               # (y_a, z_a) of the beam axis, through G [m]
    ei_vertical: float                      # bending stiffness about y [N m^2]
    ei_horizontal: float                    # bending stiffness about z [N m^2]
    gj: float                               # torsional stiffness [N m^2]
    n_vertical: int = 2
    n_horizontal: int = 2
    n_torsion: int = 1


@dataclass(frozen=True)
class BemSettings:
    """Settings of the boundary-element run of the precompute."""

    panel_size: float = 1.25
    lid_depth: float = 0.3
    lid_inset: float = 0.5
    omega_min: float = 0.02
    omega_max: float = 3.0
    omega_step: float = 0.02
    headings_deg: tuple[float, ...] = tuple(float(h) for h in range(0, 360, 15))

    @property
    def omega(self) -> np.ndarray:
        """Finite wave frequencies of the run [rad/s]."""
        n = int(round((self.omega_max - self.omega_min) / self.omega_step)) + 1
        return self.omega_min + self.omega_step * np.arange(n)


@dataclass(frozen=True)
class Case:
    """Everything the precompute needs to build a database."""

    name: str
    hull: BoxHull
    total_mass: float
    centre_of_gravity: tuple[float, float, float]
    radii_of_gyration: tuple[float, float, float]
    payload: Payload | None
    rho: float = 1025.0
    g: float = 9.81
    water_depth: float = math.inf
    bem: BemSettings = field(default_factory=BemSettings)
    source: str = ""
    structure: BeamStructure | None = None

    def without_payload_modes(self) -> "Case":
        """Return the same case with the payload fixed at its hanging position (no pendulum modes)."""
        return Case(self.name + "_fixed_payload", self.hull, self.total_mass,
                    self.centre_of_gravity, self.radii_of_gyration, None,
                    self.rho, self.g, self.water_depth, self.bem, self.source, self.structure)

    def metadata(self) -> dict[str, Any]:
        """Flat dictionary of the case parameters, stored in the database as ``case_*`` keys."""
        meta: dict[str, Any] = {
            "case_name": self.name,
            "case_hull_length": self.hull.length,
            "case_hull_beam": self.hull.beam,
            "case_hull_draft": self.hull.draft,
            "case_total_mass": self.total_mass,
            "case_centre_of_gravity": np.asarray(self.centre_of_gravity, dtype=float),
            "case_radii_of_gyration": np.asarray(self.radii_of_gyration, dtype=float),
        }
        if self.payload is not None:
            meta.update({
                "case_payload_mass": self.payload.mass,
                "case_wire_length": self.payload.wire_length,
                "case_crane_tip": np.asarray(self.payload.crane_tip, dtype=float),
            })
        if self.structure is not None:
            st = self.structure
            meta.update({
                "case_structure_mass_per_length": st.mass_per_length,
                "case_structure_section_radii": np.asarray(st.section_radii, dtype=float),
                "case_structure_axis": np.asarray(st.axis, dtype=float),
                "case_structure_ei_vertical": st.ei_vertical,
                "case_structure_ei_horizontal": st.ei_horizontal,
                "case_structure_gj": st.gj,
                "case_structure_n_modes": np.array([st.n_vertical, st.n_horizontal, st.n_torsion]),
            })
        return meta


def _get(mapping: dict, key: str, where: str) -> Any:
    if not isinstance(mapping, dict) or key not in mapping:
        raise CaseError(f"{where}: missing field '{key}'")
    return mapping[key]


def _positive(value: Any, where: str) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise CaseError(f"{where}: expected a number, found {value!r}") from None
    if not math.isfinite(x) or x <= 0.0:
        raise CaseError(f"{where}: expected a finite positive number, found {value!r}")
    return x


def _vector3(value: Any, where: str) -> tuple[float, float, float]:
    try:
        v = tuple(float(c) for c in value)
    except (TypeError, ValueError):
        raise CaseError(f"{where}: expected a list of 3 numbers [x, y, z], found {value!r}") from None
    if len(v) != 3 or not all(math.isfinite(c) for c in v):
        raise CaseError(f"{where}: expected a list of 3 finite numbers [x, y, z], found {value!r}")
    return v  # type: ignore[return-value]


def case_from_dict(data: dict, source: str = "<dict>") -> Case:
    """Build and check a :class:`Case` from the parsed YAML mapping ``data``."""
    if not isinstance(data, dict):
        raise CaseError(f"{source}: the case file must be a YAML mapping, found {type(data).__name__}")
    env = data.get("environment", {}) or {}
    hull_data = _get(data, "hull", source)
    if hull_data.get("type", "box") != "box":
        raise CaseError(f"{source}: hull.type must be 'box' (the only hull type so far), "
                        f"found {hull_data.get('type')!r}")
    hull = BoxHull(_positive(_get(hull_data, "length", f"{source}: hull"), f"{source}: hull.length"),
                   _positive(_get(hull_data, "beam", f"{source}: hull"), f"{source}: hull.beam"),
                   _positive(_get(hull_data, "draft", f"{source}: hull"), f"{source}: hull.draft"))
    mass_data = _get(data, "mass", source)
    total_mass = _positive(_get(mass_data, "total_mass", f"{source}: mass"), f"{source}: mass.total_mass")
    cog = _vector3(_get(mass_data, "centre_of_gravity", f"{source}: mass"), f"{source}: mass.centre_of_gravity")
    radii = _vector3(_get(mass_data, "radii_of_gyration", f"{source}: mass"), f"{source}: mass.radii_of_gyration")
    if min(radii) <= 0.0:
        raise CaseError(f"{source}: mass.radii_of_gyration must be positive, found {list(radii)}")
    payload = None
    if data.get("payload") is not None:
        p = data["payload"]
        payload = Payload(_positive(_get(p, "mass", f"{source}: payload"), f"{source}: payload.mass"),
                          _positive(_get(p, "wire_length", f"{source}: payload"), f"{source}: payload.wire_length"),
                          _vector3(_get(p, "crane_tip", f"{source}: payload"), f"{source}: payload.crane_tip"))
        if payload.mass >= total_mass:
            raise CaseError(f"{source}: payload.mass ({payload.mass} kg) must be less than mass.total_mass "
                            f"({total_mass} kg), which includes it")
    structure = None
    if data.get("structure") is not None:
        if payload is not None:
            raise CaseError(f"{source}: a flexible structure with a payload is not supported yet; "
                            "remove 'payload' or 'structure'")
        structure = _structure(data["structure"], hull, total_mass, cog, radii, source)
    rho = _positive(env.get("rho", 1025.0), f"{source}: environment.rho")
    g = _positive(env.get("g", 9.81), f"{source}: environment.g")
    depth = float(env.get("water_depth", math.inf))
    if not depth > 0.0:
        raise CaseError(f"{source}: environment.water_depth must be positive or .inf, found {depth}")
    if math.isfinite(depth):
        raise CaseError(f"{source}: only deep water (water_depth: .inf) is supported so far, found {depth}")
    bem_data = data.get("bem", {}) or {}
    defaults = BemSettings()
    try:
        headings = bem_data.get("headings_deg", defaults.headings_deg)
        if isinstance(headings, dict):
            headings = np.arange(float(headings["start"]), float(headings["stop"]) + 1e-9,
                                 float(headings["step"]))
        bem = BemSettings(
            panel_size=_positive(bem_data.get("panel_size", defaults.panel_size), f"{source}: bem.panel_size"),
            lid_depth=_positive(bem_data.get("lid_depth", defaults.lid_depth), f"{source}: bem.lid_depth"),
            lid_inset=_positive(bem_data.get("lid_inset", defaults.lid_inset), f"{source}: bem.lid_inset"),
            omega_min=_positive(bem_data.get("omega_min", defaults.omega_min), f"{source}: bem.omega_min"),
            omega_max=_positive(bem_data.get("omega_max", defaults.omega_max), f"{source}: bem.omega_max"),
            omega_step=_positive(bem_data.get("omega_step", defaults.omega_step), f"{source}: bem.omega_step"),
            headings_deg=tuple(float(h) for h in headings),
        )
    except (KeyError, TypeError, ValueError) as exc:
        if isinstance(exc, CaseError):
            raise
        raise CaseError(f"{source}: bad 'bem' section ({exc}); headings_deg is a list of degrees "
                        "or {start, stop, step}") from None
    if bem.omega_max <= bem.omega_min:
        raise CaseError(f"{source}: bem.omega_max ({bem.omega_max}) must exceed bem.omega_min ({bem.omega_min})")
    if bem.lid_depth >= hull.draft:
        raise CaseError(f"{source}: bem.lid_depth ({bem.lid_depth} m) must be less than the draft ({hull.draft} m)")
    return Case(str(data.get("name", Path(source).stem)), hull, total_mass, cog, radii, payload,
                rho, g, depth, bem, source, structure)


def _structure(st: Any, hull: BoxHull, total_mass: float, cog, radii, source: str) -> BeamStructure:
    """
    Read the ``structure`` section: a free-free beam of uniform mass per length along the hull.

    Uniform mass per length fixes the pitch and yaw radii of gyration to
    ``k^2 = L^2/12 + r^2`` with ``r`` the section's radius of gyration; the
    section radii are taken from ``mass.radii_of_gyration`` and must also give
    the roll radius, ``k_xx^2 = r_y^2 + r_z^2``.
    """
    where = f"{source}: structure"
    if not isinstance(st, dict):
        raise CaseError(f"{where}: expected a mapping, found {st!r}")
    if st.get("type", "free_free_beam") != "free_free_beam":
        raise CaseError(f"{where}.type must be 'free_free_beam', found {st.get('type')!r}")
    length = hull.length
    kxx, kyy, kzz = radii
    r_z2, r_y2 = kyy ** 2 - length ** 2 / 12.0, kzz ** 2 - length ** 2 / 12.0
    if r_z2 <= 0.0 or r_y2 <= 0.0 or abs(r_y2 + r_z2 - kxx ** 2) > 1e-4 * kxx ** 2:
        raise CaseError(
            f"{source}: mass.radii_of_gyration {list(radii)} cannot belong to a beam of uniform mass per "
            f"length {length} m long: pitch and yaw need k^2 = L^2/12 + r^2 (r the section radius, "
            f"k > {length / math.sqrt(12.0):.4f} m) and roll k_xx^2 = r_y^2 + r_z^2")
    n_modes = st.get("n_modes", {}) or {}
    try:
        counts = [int(n_modes.get(k, d)) for k, d in (("vertical", 2), ("horizontal", 2), ("torsion", 1))]
    except (TypeError, ValueError, AttributeError):
        raise CaseError(f"{where}.n_modes: expected {{vertical: n, horizontal: n, torsion: n}}, "
                        f"found {n_modes!r}") from None
    if min(counts) < 0:
        raise CaseError(f"{where}.n_modes: counts must be >= 0, found {counts}")
    return BeamStructure(
        length=length, mass_per_length=total_mass / length,
        section_radii=(math.sqrt(r_y2), math.sqrt(r_z2)), axis=(cog[1], cog[2]),
        ei_vertical=_positive(_get(st, "ei_vertical", where), f"{where}.ei_vertical"),
        ei_horizontal=_positive(_get(st, "ei_horizontal", where), f"{where}.ei_horizontal"),
        gj=_positive(_get(st, "gj", where), f"{where}.gj"),
        n_vertical=counts[0], n_horizontal=counts[1], n_torsion=counts[2])


def load_case(path: str | Path) -> Case:
    """Read a case YAML file; raise :class:`CaseError` with the field at fault."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise CaseError(f"cannot read case file {path}: {exc.strerror}") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise CaseError(f"{path}: not valid YAML: {exc}") from None
    return case_from_dict(data, str(path))
