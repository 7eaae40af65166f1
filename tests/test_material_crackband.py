"""The crack band of continuum.material (``[damage] crack_band``; Bažant & Oh 1983): the energy a
spall crack normal to r dissipates per unit crack area is G_f = K_Ic²/E_100 whatever the cell size,
where the local criterion (the band off) dissipates σ_s² h/(2 E1), proportional to h."""
from mpi4py import MPI  # noqa: F401  (before dolfinx)

import copy

import numpy as np
import pytest

from continuum.material import MaterialModel
from continuum.materials import load_material


def _lif(band: bool) -> dict:
    d = copy.deepcopy(load_material("LiF"))
    d["damage"]["crack_band"] = band
    return d


def _pull_to_crack(mat, h, n=20000):
    """Uniaxial strain (F = diag(λ, 1, 1)) of one point with radial cell size h until it has cracked;
    returns the nominal work per unit crack area h ∫ P_rr dλ (P_rr = σ_rr for F_tt = F_zz = 1), the
    heat per unit area h ρ0 e and the damage."""
    st = mat.init_state(1)
    lam_end = 1.0 + 1.5 * 2.0 * 0.75 / (mat.spall * h)   # beyond the band's opening ε_f = 2 G_f/(σ_s h)
    W, s_old, l_old = 0.0, 0.0, 1.0
    for lam in np.linspace(1.0, lam_end, n + 1)[1:]:
        F = np.zeros((1, 3, 3))
        F[0] = np.diag([lam, 1.0, 1.0])
        s = mat.update(st, F, 1e-12, h=np.full(1, h))[0, 0, 0]
        W += 0.5 * (s + s_old) * (lam - l_old)
        s_old, l_old = s, lam
    return W * h, st["e"][0] * mat.rho0 * h, st["damage"][0]


def test_lif_fracture_energy_from_the_cited_inputs():
    mat = MaterialModel(_lif(True))
    E100 = (111e9 - 42e9) * (111e9 + 2 * 42e9) / (111e9 + 42e9)   # Briscoe & Squire C11, C12
    assert mat.G_f == pytest.approx(0.25e6 ** 2 / E100, rel=1e-12)
    assert mat.G_f == pytest.approx(2 * 0.34, rel=0.05)            # = 2 γ_s (Gilman 1960)
    assert MaterialModel(_lif(False)).G_f == 0.0
    assert load_material("LiF")["damage"]["crack_band"] is True     # the shipped model has the band


@pytest.mark.parametrize("h", [5e-9, 20e-9, 80e-9, 320e-9])
def test_energy_per_crack_area_is_G_f_whatever_the_cell_size(h):
    """With the band the work to crack a cell is G_f per unit area (to 0.5 %, the step's
    trapezoid), and all of it is heat; the local criterion gives σ_s² h/(2 E1) ≪ G_f."""
    mat = MaterialModel(_lif(True))
    work, heat, dmg = _pull_to_crack(mat, h)
    assert dmg == 1.0
    assert work == pytest.approx(mat.G_f, rel=5e-3)
    assert heat == pytest.approx(work, rel=5e-3)
    local, _, dmg0 = _pull_to_crack(MaterialModel(_lif(False)), h)
    assert dmg0 == 1.0
    assert local == pytest.approx(mat.spall ** 2 * h / (2 * mat.E1), rel=0.05)
    assert local < 0.5 * mat.G_f


def test_softening_is_linear_in_the_opening_and_intact_by_the_majority_rule():
    mat = MaterialModel(_lif(True))
    h = 20e-9
    st = mat.init_state(1)
    ef = mat.crack_opening_strain(h)
    sig, dmg = [], []
    for lam in np.linspace(1.0, 1.0 + 0.5 * ef, 2001)[1:]:
        F = np.zeros((1, 3, 3))
        F[0] = np.diag([lam, 1.0, 1.0])
        sig.append(mat.update(st, F, 1e-12, h=np.full(1, h))[0, 0, 0])
        dmg.append(st["damage"][0])
    sig, dmg = np.array(sig), np.array(dmg)
    assert np.max(sig) <= mat.spall * (1 + 1e-9)
    assert 0.0 < dmg[-1] < 0.5                                      # softening, not cracked
    # σ_rr = σ_s (1 − w), w = 2 damage (after the step that crosses σ_s: it books its whole radial
    # strain increment as opening, an O(step) undershoot there)
    on = dmg > 0
    first = int(np.argmax(on))
    assert sig[first] == pytest.approx(mat.spall * (1.0 - 2.0 * dmg[first]), rel=1e-2)
    on[first] = False
    assert np.allclose(sig[on], mat.spall * (1.0 - 2.0 * dmg[on]), rtol=1e-6)


def test_hoop_crack_and_band_off_keep_the_local_criterion():
    """A crack whose σ_1 is the hoop stress has no band (smeared over the circumference); without
    h (or with the band off) the point cracks at once, as before."""
    for band, h, d in ((True, 20e-9, [1.0, 1.004, 1.0]), (True, None, [1.004, 1.0, 1.0]),
                       (False, 20e-9, [1.004, 1.0, 1.0])):
        mat = MaterialModel(_lif(band))
        st = mat.init_state(1)
        for k in range(1, 11):
            F = np.diag(1.0 + (np.array(d) - 1.0) * k / 10)[None]
            mat.update(st, F, 1e-12, h=None if h is None else np.full(1, h))
        assert st["damage"][0] == 1.0, (band, h, d)


def test_fused_equals_reference_with_the_crack_band():
    """ξ2 at 100 µm (fast preset; a wall layer breaks off after the unloading) with the band on:
    the fused loop hands each point its h_ref, the reference loop MaterialModel.update(h=h_ref)."""
    from continuum.solid.problem import SolverSettings
    from coupling.stages.slice import PRESETS
    from test_slice_fused import _assert_same, _both, beam_slice
    mat = _lif(True)
    a, b = _both(beam_slice(100e-6, mat), SolverSettings(**PRESETS["fast"]))
    _assert_same(a, b)
    soft = b.fields[-1]["damage"] if b.fields else None
    assert b.damage_radius > 0.0 and (soft is None or np.all(soft <= 1.0))
