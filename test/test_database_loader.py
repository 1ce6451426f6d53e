"""The database file: round trip, and clear errors on every kind of bad file."""

from __future__ import annotations

import numpy as np
import pytest

from floating_body_node.core.database import load_database
from floating_body_node.core.errors import DatabaseError


def _write(tmp_path, arrays, name="db.npz"):
    path = tmp_path / name
    np.savez(path, **arrays)
    return path


def test_round_trip_keeps_every_array(tmp_path, synthetic_db):
    path = tmp_path / "db.npz"
    synthetic_db.save(path)
    back = load_database(path)
    assert back.dof_names == synthetic_db.dof_names
    for key in ("omega", "heading_deg", "mass", "stiffness", "added_mass", "radiation_damping",
                "added_mass_inf", "excitation"):
        np.testing.assert_array_equal(getattr(back, key), getattr(synthetic_db, key))
    assert back.water_depth == np.inf
    assert float(back.metadata["case_payload_mass"]) == 400000.0


def test_missing_file_says_how_to_make_one(tmp_path):
    with pytest.raises(DatabaseError, match="not found.*precompute"):
        load_database(tmp_path / "nope.npz")


def test_truncated_file(tmp_path, synthetic_db):
    path = tmp_path / "db.npz"
    synthetic_db.save(path)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(DatabaseError, match="truncated or not an npz"):
        load_database(path)


def test_not_an_archive(tmp_path):
    path = tmp_path / "db.npz"
    path.write_text("omega: [1, 2, 3]\n")
    with pytest.raises(DatabaseError, match="not a readable"):
        load_database(path)


def test_pickled_objects_are_refused(tmp_path, synthetic_db):
    arrays = synthetic_db.to_arrays()
    arrays["dof_names"] = np.array(list(synthetic_db.dof_names), dtype=object)
    path = _write(tmp_path, arrays)
    with pytest.raises(DatabaseError, match="Python objects"):
        load_database(path)


def test_missing_key_is_named(tmp_path, synthetic_db):
    arrays = synthetic_db.to_arrays()
    del arrays["added_mass_inf"]
    with pytest.raises(DatabaseError, match="missing keys added_mass_inf"):
        load_database(_write(tmp_path, arrays))


@pytest.mark.parametrize("key, bad, message", [
    ("added_mass", lambda a: a[:, :6, :6], r"'added_mass': expected shape \(6, 8, 8\).*found \(6, 6, 6\)"),
    ("excitation", lambda a: a[:, :2], r"'excitation': expected shape \(6, 4, 8\)"),
    ("omega", lambda a: a[::-1], "strictly increasing"),
    ("heading_deg", lambda a: a + 400.0, r"\[0, 360\)"),
])
def test_bad_shapes_and_axes(tmp_path, synthetic_db, key, bad, message):
    arrays = synthetic_db.to_arrays()
    arrays[key] = bad(arrays[key])
    with pytest.raises(DatabaseError, match=message):
        load_database(_write(tmp_path, arrays))


def test_nan_is_located(tmp_path, synthetic_db):
    arrays = synthetic_db.to_arrays()
    arrays["radiation_damping"] = arrays["radiation_damping"].copy()
    arrays["radiation_damping"][3, 2, 2] = np.nan
    with pytest.raises(DatabaseError, match=r"'radiation_damping': 1 non-finite.*\(3, 2, 2\)"):
        load_database(_write(tmp_path, arrays))


def test_asymmetric_mass(tmp_path, synthetic_db):
    arrays = synthetic_db.to_arrays()
    arrays["mass"] = arrays["mass"].copy()
    arrays["mass"][0, 6] *= 1.01
    with pytest.raises(DatabaseError, match="'mass'.*symmetric"):
        load_database(_write(tmp_path, arrays))


def test_mass_not_positive_definite(tmp_path, synthetic_db):
    arrays = synthetic_db.to_arrays()
    arrays["mass"] = arrays["mass"].copy()
    arrays["mass"][6, 6] = -1.0
    with pytest.raises(DatabaseError, match="positive definite"):
        load_database(_write(tmp_path, arrays))


def test_infinite_frequency_added_mass_not_positive(tmp_path, synthetic_db):
    arrays = synthetic_db.to_arrays()
    arrays["added_mass_inf"] = -2.0 * arrays["mass"]
    with pytest.raises(DatabaseError, match="M \\+ A_inf must be positive definite"):
        load_database(_write(tmp_path, arrays))


def test_hydrodynamics_on_the_pendulum_are_refused(tmp_path, synthetic_db):
    arrays = synthetic_db.to_arrays()
    arrays["added_mass"] = arrays["added_mass"].copy()
    arrays["added_mass"][:, 6, 6] = 1.0
    with pytest.raises(DatabaseError, match="zero on the rows and columns.*pendulum_alpha"):
        load_database(_write(tmp_path, arrays))


def test_real_excitation_is_refused(tmp_path, synthetic_db):
    arrays = synthetic_db.to_arrays()
    arrays["excitation"] = np.abs(arrays["excitation"])
    with pytest.raises(DatabaseError, match="complex"):
        load_database(_write(tmp_path, arrays))


def test_heading_interpolation_is_periodic(synthetic_db):
    f0 = synthetic_db.excitation[:, 0]
    f3 = synthetic_db.excitation[:, 3]
    np.testing.assert_allclose(synthetic_db.excitation_at_heading(315.0), 0.5 * (f3 + f0))
    np.testing.assert_allclose(synthetic_db.excitation_at_heading(360.0 + 90.0), synthetic_db.excitation[:, 1])
