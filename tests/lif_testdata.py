"""Test material data (imported by tests; not a test module)."""
from __future__ import annotations


def lif_model_data(spall: float = 1.0e9, viscosity: float = 0.0, crack_band: bool = False) -> dict:
    """LiF data with explicit model inputs, for tests of the constitutive model's *behaviour*
    (return map, damage, energy): a fixed spall strength (the Grady inputs dropped) and a fixed
    Bingham viscosity (the calibrated entry dropped; 0 = rate independent). The shipped data's own
    numbers are tested where they are used (tests/test_material_data.py). The crack band is off (the
    local criterion these tests were measured with; tests/test_material_crackband.py tests the band)."""
    from continuum.materials import load_material
    data = load_material("LiF")
    for k in ("fracture_toughness", "spall_strain_rate"):
        data["damage"].pop(k, None)
    data["damage"]["spall_strength"] = float(spall)
    data["damage"]["crack_band"] = bool(crack_band)
    data.get("calibrated", {}).pop("strength_viscosity", None)
    data["strength"]["viscosity"] = float(viscosity)
    return data
