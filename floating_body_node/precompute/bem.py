"""
Boundary-element run of the modes with Capytaine.

Boundary-element run of the rigid modes (and flexible hull modes) with Capytaine 3.0 (the only
module importing it).

Flexible hull modes enter Capytaine as generalized dofs: arrays of the
mode's displacement ``h`` at the hull panel centres (:mod:`..core.flexible`).

The hull is meshed with its two reflection symmetries (xOz and yOz), and an
interior lid slightly below the waterline removes the irregular frequencies.
The lid stays inset from the hull walls: a lid whose edge touches the walls
shifts the roll damping by up to 13 % depending on where the edge falls.

Arrays returned follow :mod:`floating_body_node.core.conventions`: indices are
``[..., influenced_dof, radiating_dof]`` for ``A`` and ``B``, forces per metre
of wave amplitude with their phase referenced to the origin.
"""

from __future__ import annotations

import logging
import resource
import time
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from ..core.case import BemSettings, BoxHull
from ..core.conventions import CAPYTAINE_RIGID_DOF_NAMES, RIGID_DOF_NAMES
from ..core.modes import HULL, Mode
from ..core.sectional import section_dof_arrays

LOG = logging.getLogger(__name__)


@dataclass
class BemResult:
    """Hydrodynamic coefficients of the wetted modes (``dof_names``: rigid, then flexible) from one BEM run."""

    omega: np.ndarray                 # (n_omega,) [rad/s]
    heading_deg: np.ndarray           # (n_heading,) [deg]
    added_mass: np.ndarray            # (n_omega, n_b, n_b)
    radiation_damping: np.ndarray     # (n_omega, n_b, n_b)
    added_mass_inf: np.ndarray        # (n_b, n_b)
    excitation: np.ndarray            # (n_omega, n_heading, n_b) complex, FK + diffraction
    froude_krylov: np.ndarray         # (n_omega, n_heading, n_b) complex
    n_hull_panels: int
    n_lid_panels: int
    panel_size: float
    lid_depth: float
    lid_inset: float
    capytaine_version: str
    wall_time_s: float
    peak_rss_mb: float
    dof_names: tuple[str, ...] = RIGID_DOF_NAMES
    # Sectional loads (:mod:`..core.sectional`): the radiation and wave pressures of the panels
    # aft of each section, integrated against its five section modes.  Shapes
    # (n_section,), (n_omega, n_section, 5, n_b), (n_section, 5, n_b), (n_omega, n_heading, n_section, 5).
    section_x: np.ndarray | None = None
    section_added_mass: np.ndarray | None = None
    section_radiation_damping: np.ndarray | None = None
    section_added_mass_inf: np.ndarray | None = None
    section_excitation: np.ndarray | None = None
    section_froude_krylov: np.ndarray | None = None

    def section_arrays(self) -> dict:
        """Return the ``section_*`` database keys (empty without sections); see :mod:`..core.database`."""
        if self.section_x is None:
            return {}
        return {"section_x": self.section_x, "section_dof_names": np.array(self.dof_names, dtype=str),
                "section_added_mass": self.section_added_mass,
                "section_radiation_damping": self.section_radiation_damping,
                "section_added_mass_inf": self.section_added_mass_inf,
                "section_excitation": self.section_excitation,
                "section_froude_krylov": self.section_froude_krylov}

    def metadata(self) -> dict:
        """Mesh and solver metadata stored in the database as ``bem_*`` keys."""
        return {
            "bem_n_hull_panels": self.n_hull_panels,
            "bem_n_lid_panels": self.n_lid_panels,
            "bem_panel_size": self.panel_size,
            "bem_lid_depth": self.lid_depth,
            "bem_lid_inset": self.lid_inset,
            "capytaine_version": self.capytaine_version,
            "bem_wall_time_s": self.wall_time_s,
        }


def _even(n: float) -> int:
    return max(2, 2 * int(np.ceil(n / 2.0)))


def box_meshes(hull: BoxHull, panel_size: float, lid_depth: float, lid_inset: float):
    """Capytaine meshes of the wetted box hull and of its inset lid, both with two symmetries."""
    import capytaine as cpt
    from capytaine.meshes.symmetric_meshes import ReflectionSymmetricMesh

    nx = _even(hull.length / panel_size)
    ny = _even(hull.beam / panel_size)
    nz = max(1, int(np.ceil(hull.draft / panel_size)))
    hull_mesh = cpt.mesh_parallelepiped(size=(hull.length, hull.beam, hull.draft),
                                        center=(0.0, 0.0, -hull.draft / 2.0),
                                        resolution=(nx, ny, nz), missing_sides={"top"},
                                        reflection_symmetry=True, name="hull")
    lid_length = hull.length - 2.0 * lid_inset
    lid_beam = hull.beam - 2.0 * lid_inset
    # A quarter of the lid in x<0, y<0, mirrored like the hull so that the
    # joined mesh keeps both symmetries.  mesh_rectangle takes (y, x) sizes for
    # a horizontal rectangle (see Mesh.generate_lid).
    quarter = cpt.mesh_rectangle(size=(lid_beam / 2.0, lid_length / 2.0),
                                 center=(-lid_length / 4.0, -lid_beam / 4.0, -lid_depth),
                                 resolution=(ny // 2, nx // 2), normal=(0.0, 0.0, -1.0),
                                 name="quarter_lid")
    lid_mesh = ReflectionSymmetricMesh(ReflectionSymmetricMesh(quarter, plane="yOz"), plane="xOz", name="lid")
    x, y = lid_mesh.vertices[:, 0], lid_mesh.vertices[:, 1]
    if not (np.isclose(x.max(), lid_length / 2) and np.isclose(y.max(), lid_beam / 2)):
        raise RuntimeError("lid mesh does not span the expected rectangle; Capytaine's mesh_rectangle "
                           "axis convention may have changed")
    return hull_mesh, lid_mesh


def _clear_solver_caches(engine) -> None:
    """
    Free the influence matrices of the frequency just solved.

    The engine keeps the last matrices, and in Capytaine 3.0.0 the block-
    circulant matrices of symmetric meshes memoize their conversions in
    class-level ``functools.lru_cache`` s that hold every matrix ever built:
    without this, a 150-frequency sweep of the crane barge runs out of 24 GB.
    """
    from capytaine.tools import block_circulant_matrices

    engine.last_computed_inputs = None
    engine.last_computed_matrices = None
    for cls in vars(block_circulant_matrices).values():
        if isinstance(cls, type):
            for attr in vars(cls).values():
                if hasattr(attr, "cache_clear"):
                    attr.cache_clear()


def run_bem(hull: BoxHull, centre_of_gravity, settings: BemSettings, *, rho: float, g: float,
            omega: np.ndarray | None = None, progress: Callable[[int, int, float], None] | None = None,
            flexible_modes: Sequence[Mode] = (), sections: Sequence[float] = (),
            section_axis: tuple[float, float] = (0.0, 0.0)) -> BemResult:
    """
    Solve the radiation and diffraction problems of the six rigid modes and of ``flexible_modes``.

    Parameters
    ----------
    hull
        The box hull.
    centre_of_gravity
        Rotation centre of the rigid modes (the total centre of gravity G) [m].
    settings
        Mesh, lid, frequency and heading settings.
    rho, g
        Water density [kg/m^3] and gravity [m/s^2].
    omega
        Finite frequencies [rad/s]; default ``settings.omega``.  The infinite
        frequency is always added for ``added_mass_inf``.
    progress
        Called as ``progress(done, total, elapsed_s)`` after each frequency.
    flexible_modes
        Hull modes given to Capytaine as generalized dofs (their displacement
        at the panel centres); they follow the rigid modes in the result.
    sections
        Abscissae [m] of the sections whose aft panels' pressures are integrated
        against the section modes of :mod:`..core.sectional` (extra influenced
        dofs, not radiated); they must fall on panel edges.
    section_axis
        ``(y, z)`` of the beam axis, the moment centre of the sectional loads [m].

    Returns
    -------
    BemResult

    """
    import capytaine as cpt
    from capytaine.bem.airy_waves import froude_krylov_force

    t0 = time.perf_counter()
    omega = settings.omega if omega is None else np.asarray(omega, dtype=float)
    headings_deg = np.asarray(settings.headings_deg, dtype=float)
    hull_mesh, lid_mesh = box_meshes(hull, settings.panel_size, settings.lid_depth, settings.lid_inset)
    body_dofs = dict(cpt.rigid_body_dofs(rotation_center=np.asarray(centre_of_gravity, float)))
    centres = np.asarray(hull_mesh.faces_centers)
    for mode in flexible_modes:
        body_dofs[mode.name] = mode.displacement(centres, HULL)
    sections = [float(x) for x in sections]
    edges = np.unique(np.round(np.asarray(hull_mesh.vertices)[:, 0], 9))
    off_edge = [x for x in sections if not np.any(np.isclose(edges, x, atol=1e-6))]
    if off_edge:
        raise ValueError(f"sections at x = {off_edge} m do not fall on the panel edges of the "
                         f"{settings.panel_size} m mesh (x = {edges[0]:g} ... {edges[-1]:g} m every "
                         f"{edges[1] - edges[0]:g} m); choose sections on the edges")
    section_dofs = []
    for k, x_s in enumerate(sections):
        for q, field in enumerate(section_dof_arrays(x_s, section_axis, centres,
                                                     np.asarray(hull_mesh.faces_normals))):
            name = f"section_{k}_{q}"
            body_dofs[name] = field
            section_dofs.append(name)
    body = cpt.FloatingBody(mesh=hull_mesh, lid_mesh=lid_mesh, dofs=body_dofs, name="hull")
    dofs = list(CAPYTAINE_RIGID_DOF_NAMES) + [m.name for m in flexible_modes]
    n_b = len(dofs)
    n_s = len(sections)
    engine = cpt.DefaultMatrixEngine()
    solver = cpt.BEMSolver(engine=engine)
    n_om, n_hd = len(omega), len(headings_deg)
    added_mass = np.zeros((n_om, n_b, n_b))
    damping = np.zeros((n_om, n_b, n_b))
    excitation = np.zeros((n_om, n_hd, n_b), dtype=complex)
    froude_krylov = np.zeros((n_om, n_hd, n_b), dtype=complex)
    sec_a = np.zeros((n_om, n_s * 5, n_b))
    sec_b = np.zeros((n_om, n_s * 5, n_b))
    sec_f = np.zeros((n_om, n_hd, n_s * 5), dtype=complex)
    sec_fk = np.zeros((n_om, n_hd, n_s * 5), dtype=complex)
    common = dict(body=body, water_depth=np.inf, rho=rho, g=g)

    def radiation(w):
        a = np.zeros((n_b, n_b))
        b = np.zeros((n_b, n_b))
        sa = np.zeros((n_s * 5, n_b))
        sb = np.zeros((n_s * 5, n_b))
        for j, rad in enumerate(dofs):
            res = solver.solve(cpt.RadiationProblem(omega=w, radiating_dof=rad, **common), keep_details=False)
            for i, inf in enumerate(dofs):
                a[i, j] = res.added_mass[inf]
                b[i, j] = res.radiation_damping[inf]
            for i, inf in enumerate(section_dofs):
                sa[i, j] = res.added_mass[inf]
                sb[i, j] = res.radiation_damping[inf]
        return a, b, sa, sb

    for k, w in enumerate(omega):
        added_mass[k], damping[k], sec_a[k], sec_b[k] = radiation(float(w))
        for h, beta in enumerate(np.deg2rad(headings_deg)):
            pb = cpt.DiffractionProblem(omega=float(w), wave_direction=float(beta), **common)
            res = solver.solve(pb, keep_details=False)
            fk = froude_krylov_force(pb)
            for i, inf in enumerate(dofs):
                froude_krylov[k, h, i] = fk[inf]
                excitation[k, h, i] = res.forces[inf] + fk[inf]
            for i, inf in enumerate(section_dofs):
                sec_fk[k, h, i] = fk[inf]
                sec_f[k, h, i] = res.forces[inf] + fk[inf]
        _clear_solver_caches(engine)
        if progress is not None:
            progress(k + 1, n_om, time.perf_counter() - t0)
    added_mass_inf, _, sec_a_inf, _ = radiation(np.inf)
    _clear_solver_caches(engine)
    section = {}
    if n_s:
        section = dict(section_x=np.array(sections), section_added_mass=sec_a.reshape(n_om, n_s, 5, n_b),
                       section_radiation_damping=sec_b.reshape(n_om, n_s, 5, n_b),
                       section_added_mass_inf=sec_a_inf.reshape(n_s, 5, n_b),
                       section_excitation=sec_f.reshape(n_om, n_hd, n_s, 5),
                       section_froude_krylov=sec_fk.reshape(n_om, n_hd, n_s, 5))
    peak_rss_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    return BemResult(omega=omega, heading_deg=headings_deg, added_mass=added_mass,
                     radiation_damping=damping, added_mass_inf=added_mass_inf,
                     excitation=excitation, froude_krylov=froude_krylov,
                     n_hull_panels=int(hull_mesh.nb_faces), n_lid_panels=int(lid_mesh.nb_faces),
                     panel_size=settings.panel_size, lid_depth=settings.lid_depth,
                     lid_inset=settings.lid_inset, capytaine_version=cpt.__version__,
                     wall_time_s=time.perf_counter() - t0, peak_rss_mb=peak_rss_mb,
                     dof_names=tuple(RIGID_DOF_NAMES) + tuple(m.name for m in flexible_modes), **section)
