"""
Conventions used everywhere in :mod:`floating_body_node`.

This is the one place where the frames, the order and the sign of the modes are
written down; every other module refers here.

Frames and units
----------------
SI units throughout (m, kg, s, N, rad) unless a name carries its unit
(``heading_deg``).  The earth-fixed frame has its origin at the calm waterline,
midship, on the centreline, with x forward, y to port and z up.  Gravity is
``-g k``.  The body frame (G, x', y', z') coincides with the earth frame at rest.

Modes (generalized degrees of freedom)
--------------------------------------
The state of the vessel is the vector of modal amplitudes ``xi`` of
Malenica & Bigot, eq. (15): the first six are the rigid modes, the others
generalized modes (the two payload pendulum rotations; later, flexible hull
modes).  Each mode ``i`` is a displacement field ``h_i(x)`` with gradient
``[grad h_i](x)`` (the Jacobian ``d h_a / d x_b``), so that a material point at
``x`` moves by ``sum_i xi_i h_i(x)``.

==== =============== ================================================ ========
 #    name            mode shape h_i(x)                                unit
==== =============== ================================================ ========
 0    surge           i (translation of G)                             m
 1    sway            j                                                m
 2    heave           k                                                m
 3    roll            i x (x - G), rotation about G                    rad
 4    pitch           j x (x - G)                                      rad
 5    yaw             k x (x - G)                                      rad
 6    pendulum_alpha  j x (x - T) on the payload, 0 elsewhere: -l i    rad
 7    pendulum_gamma  i x (x - T) on the payload, 0 elsewhere: +l j    rad
==== =============== ================================================ ========

A case with a flexible structure (``config/elastic_barge.yaml``, no payload)
has, after the six rigid modes, the free-free beam modes of
:mod:`.flexible` (beam axis through G, along x), in this order:

====================== ============================================== ======
 name                   mode shape                                     unit
====================== ============================================== ======
 vertical_bending_n     ``(-(z - z_G) w_n', 0, w_n)``, n + 1 nodes      m
 horizontal_bending_n   ``(-y v_n', v_n, 0)``, n + 1 nodes              m
 torsion_n              ``theta_n (0, -(z - z_G), y)``                  rad
====================== ============================================== ======

with ``w_n = v_n`` the free-free Euler-Bernoulli shapes and ``theta_n`` the
free-free torsion shapes, scaled to ``+1`` at the bow (``x = +L/2``): a
positive amplitude lifts the bow (bending in y: moves it to port; torsion:
turns its port side up).  The 3-node (n = 2) bending shapes also carry a small
rigid rotation that keeps them mass-orthogonal to pitch and yaw (bow value
0.96 for the elastic barge; see :mod:`.flexible`).

``T`` is the crane tip and ``l`` the wire length; the payload hangs at
``P = T - l k``.  ``pendulum_alpha`` is the rotation of the wire relative to
the hull about y' (the paper's ``h_7 = -l i'``, gradient ``[j']``): a positive
alpha swings the payload toward -x.  ``pendulum_gamma`` is the rotation about
x' (``h_8 = +l j'``, gradient ``[i']``): a positive gamma swings it toward +y.
The pendulum angles are relative to the hull, so the absolute swing of the wire
about x is ``roll + pendulum_gamma`` and about y ``pitch + pendulum_alpha``.

Waves and time dependence
-------------------------
Headings as in Capytaine: ``heading_deg = 0`` is a wave travelling toward +x
(following seas for a vessel heading +x), 90 toward +y (beam seas from
starboard).  A regular wave of amplitude ``a`` has elevation
``eta(x, y, t) = Re[a exp(i (k x cos(beta) + k y sin(beta)) - i omega t)]``.
Complex amplitudes ``X`` mean ``Re[X exp(-i omega t)]``, also as in Capytaine;
phases are relative to the wave elevation at the origin, and a positive phase
is a lag: ``x(t) = |X| cos(omega t - phase)``.

Excitation forces are per metre of wave amplitude, the Froude-Krylov plus the
diffraction part, with their phase referenced to the elevation at the origin.
"""

from __future__ import annotations

__all__ = ["RIGID_DOF_NAMES", "PENDULUM_DOF_NAMES", "CAPYTAINE_RIGID_DOF_NAMES"]

RIGID_DOF_NAMES: tuple[str, ...] = ("surge", "sway", "heave", "roll", "pitch", "yaw")
PENDULUM_DOF_NAMES: tuple[str, ...] = ("pendulum_alpha", "pendulum_gamma")
N_RIGID = 6

#: Capytaine's names of the rigid dofs, in our order.
CAPYTAINE_RIGID_DOF_NAMES: tuple[str, ...] = ("Surge", "Sway", "Heave", "Roll", "Pitch", "Yaw")

#: Unit of the modal amplitude, per mode kind, for CSV headers and docs.
TRANSLATION_UNIT = "m"
ROTATION_UNIT = "rad"


def dof_unit(name: str) -> str:
    """Return the SI unit of the amplitude of the mode called ``name``."""
    if name in ("surge", "sway", "heave") or "bending" in name:
        return TRANSLATION_UNIT
    return ROTATION_UNIT
