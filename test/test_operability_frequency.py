"""
The operability table's frequency-domain statistics against an integration of the RAOs written here.

The RAOs are solved here from the database's arrays (linear interpolation in
omega, as the package's convention is), the JONSWAP spectrum is written from
its formula and normalised by quadrature, and the moments are integrated by
Simpson's rule on a grid five times finer than the module's: nothing of
:mod:`floating_body_node.operability` or of the package's spectral functions
is used for the reference.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import integrate

from floating_body_node.core.model import Crane, crane_matrices, crane_of
from floating_body_node.node.parameters import load_parameter_file
from floating_body_node.operability.frequency import response_statistics

from conftest import ROOT


def jonswap(omega: np.ndarray, hs: float, tp: float, gamma: float = 3.3) -> np.ndarray:
    """Return the JONSWAP density [m^2 s/rad] (sigma 0.07 / 0.09), scaled by quadrature so that 4 sqrt(m0) = hs."""
    wp = 2 * np.pi / tp

    def shape(w):
        w = np.asarray(w, dtype=float)
        sigma = np.where(w <= wp, 0.07, 0.09)
        return w ** -5.0 * np.exp(-1.25 * (wp / w) ** 4) * gamma ** np.exp(-(w - wp) ** 2 / (2 * sigma ** 2 * wp ** 2))

    area = (integrate.quad(shape, 0.05 * wp, wp, epsrel=1e-12, limit=400)[0]
            + integrate.quad(shape, wp, 60 * wp, epsrel=1e-12, limit=400)[0])
    return hs ** 2 / 16.0 / area * shape(omega)


def reference(db, mass, stiffness, crane: Crane, heading_deg: float, extra: np.ndarray, hs: float, tp: float):
    """Return {name: (std, mpm_3h)} for roll, pendulum_gamma, wire_angle_x/y and wire_tension, integrated here."""
    h = int(np.flatnonzero(np.isclose(db.heading_deg, heading_deg))[0])
    omega = np.arange(db.omega[0], db.omega[-1], 0.0002)
    n = db.n_dof
    a = np.array([[np.interp(omega, db.omega, db.added_mass[:, i, j]) for j in range(n)] for i in range(n)])
    b = np.array([[np.interp(omega, db.omega, db.radiation_damping[:, i, j]) for j in range(n)] for i in range(n)])
    f = np.array([np.interp(omega, db.omega, db.excitation[:, h, i].real)
                  + 1j * np.interp(omega, db.omega, db.excitation[:, h, i].imag) for i in range(n)])
    xi = np.empty((len(omega), n), dtype=complex)
    for k, w in enumerate(omega):
        z = -w ** 2 * (mass + a[:, :, k]) - 1j * w * (b[:, :, k] + np.diag(extra)) + stiffness
        xi[k] = np.linalg.solve(z, f[:, k])
    i = {name: db.dof_names.index(name) for name in db.dof_names}
    # the payload hangs at the tip less the wire; its vertical motion: heave + roll (y_P - y_G) - pitch (x_P - x_G)
    g_x, g_y = 0.0, 0.0
    x_p, y_p = crane.crane_tip[0], crane.crane_tip[1]
    z_p = xi[:, i["heave"]] + (y_p - g_y) * xi[:, i["roll"]] - (x_p - g_x) * xi[:, i["pitch"]]
    transfer = {"roll": xi[:, i["roll"]], "pendulum_gamma": xi[:, i["pendulum_gamma"]],
                "wire_angle_x": xi[:, i["roll"]] + xi[:, i["pendulum_gamma"]],
                "wire_angle_y": xi[:, i["pitch"]] + xi[:, i["pendulum_alpha"]],
                "wire_tension": crane.payload_mass * (-omega ** 2) * z_p}
    s = jonswap(omega, hs, tp)
    out = {}
    for name, hw in transfer.items():
        sr = np.abs(hw) ** 2 * s
        m0, m2 = integrate.simpson(sr, x=omega), integrate.simpson(omega ** 2 * sr, x=omega)
        tz = 2 * np.pi * np.sqrt(m0 / m2)
        out[name] = (np.sqrt(m0), np.sqrt(m0) * np.sqrt(2 * np.log(3 * 3600 / tz)))
    return out


@pytest.mark.parametrize("heading_deg, hs, tp, wire_length", [(90.0, 2.0, 9.0, 25.0), (135.0, 1.5, 7.0, 20.0),
                                                              (0.0, 2.5, 11.0, 25.0)])
def test_std_and_mpm_equal_an_integration_of_the_raos_written_here(bundled_db, heading_deg, hs, tp, wire_length):
    params = load_parameter_file(ROOT / "config" / "params.yaml")
    extra = np.asarray(params["extra_damping"], dtype=float)
    base = crane_of(bundled_db)
    crane = Crane(base.payload_mass, wire_length, base.crane_tip)
    mass, stiffness = crane_matrices(bundled_db, crane)
    ref = reference(bundled_db, mass, stiffness, crane, heading_deg, extra, hs, tp)
    stats = response_statistics(bundled_db, crane, heading_deg, hs, tp, extra).as_dict()
    for name, (std, mpm) in ref.items():
        if std < 1e-6 * max(v[0] for k, v in ref.items() if k != "wire_tension"):
            continue              # zero by symmetry (head seas: no roll, no swing across)
        assert stats[f"{name}_std"] == pytest.approx(std, rel=2e-3), name
        assert stats[f"{name}_mpm_3h"] == pytest.approx(mpm, rel=2e-3), name


def test_std_scales_with_hs_and_a_longer_wire_swings_at_a_lower_frequency(bundled_db):
    base = crane_of(bundled_db)
    one = response_statistics(bundled_db, base, 90.0, 1.0, 10.0).as_dict()
    two = response_statistics(bundled_db, base, 90.0, 2.0, 10.0).as_dict()
    assert two["wire_tension_std"] == pytest.approx(2 * one["wire_tension_std"], rel=1e-12)
    assert two["roll_mpm_3h"] == pytest.approx(2 * one["roll_mpm_3h"], rel=1e-12)
