"""The (r, z) channel on the depth slice's end-state hot channel (continuum/solid/channel.py with
``ChannelProblem.hot_channel`` and ``r_1e``; docs/ENDSTATE.md §1–2, docs/CHANNEL.md).

The channel must share the slice's piston law, material and energy balance: its wall starts at the
melt radius r_m(z) of the Gaussian deposition, every wall segment's law is the slice's hot-channel
``GasPiston`` at its depth (the vapour's E_drive over A_v with A_off, the condensed crushable stop),
the crystal outside r_m is heated by the profile's tail at t = 0, and the gas column carries E_drive
in the area open to the vapour. Verification: the z-invariant strip at 390 µm reproduces the slice
with ``deposition_profile = true, slow_stage = false``.
"""
from mpi4py import MPI  # noqa: F401  (before dolfinx)

import copy
import math

import numpy as np
import pytest

from continuum.materials import load_material
from continuum.solid.channel import ChannelProblem, ChannelSettings, run_channel
from continuum.solid.hotcore import HotChannel, core_thermo
from continuum.solid.piston import GasPiston, PrescribedPressure, piston_params
from continuum.solid.problem import SolverSettings, solid_material
from xcav.errors import InputError

Z390 = 390e-6


def lif(viscosity: bool = True) -> dict:
    """The shipped LiF data with the crack band off (the channel's general 3×3 path has the local
    crack criterion only; the slice's diagonal path would otherwise regularise its spall cracks).
    ``viscosity=False`` also drops the calibrated Bingham viscosity of the intact crystal (the
    general path's dissipation is backward Euler, the diagonal path's trapezoidal: see the strip
    tests)."""
    data = copy.deepcopy(load_material("LiF"))
    data["damage"]["crack_band"] = False
    if not viscosity:
        data.get("calibrated", {}).pop("strength_viscosity", None)
        data["strength"]["viscosity"] = 0.0
    return data


def paper_beam():
    from coupling.beam import Beam
    from coupling.scene import resolve
    sc = resolve({"beam": {"pulse_energies": ["81 uJ"], "spot_fwhm": "0.41 um", "photon_energy": "9 keV",
                           "m2": 3.0, "attenuation_length": "475 um"}})
    return Beam.from_scene(sc.beam, load_material("LiF"))


def slice_at(z, data, t_end, **kw):
    """The slice as the stage builds it with deposition_profile = true, slow_stage = false."""
    from coupling.stages.slice import slice_problem
    return slice_problem(paper_beam(), z, data, piston_params(data), {"deposition_profile": True, "slow_stage": False},
                         r_out=40e-6, t_end=t_end, **kw)


def strip_of(sp, n_wall, t_end, **kw):
    """The z-invariant (r, z) strip of the slice problem ``sp``: one row of cells (rollers on top and
    bottom), the same material, piston parameters, deposition and radial mesh."""
    core = HotChannel.gaussian(sp.hot_channel, sp.xi, sp.r_1e)
    hz = core.r_core / n_wall
    pb = ChannelProblem(material=sp.material, piston=sp.piston, r_1e=sp.r_1e, hot_channel=sp.hot_channel, xi=sp.xi,
                        depth0=sp.depth, z_max=hz, r_out=sp.r_out, surface_bc="roller", t_end=t_end, **kw)
    return pb, hz


def _pair(t_end, viscosity, n_wall=8.0):
    from continuum.solid.slice import run_slice
    data = lif(viscosity)
    sp = slice_at(Z390, data, t_end)
    kw = dict(n_wall=n_wall, grading=1.06, h_max=1e-6, rezone=False, n_history=400)
    sl = run_slice(sp, SolverSettings(**kw))
    pb, hz = strip_of(sp, n_wall, t_end)
    ch = run_channel(pb, ChannelSettings(**kw, h_surf=0.999 * hz, grading_z=1.0))
    return sl, ch


# ---------------------------------------------------------------- the problem and its laws
def test_wall_and_segment_laws_are_the_slices_hot_channel():
    """With the deposition profile the wall is the melt radius r_m(z) of HotChannel.gaussian at each
    depth (≈ 0.53–0.55 µm for ξ2, docs/ENDSTATE.md §1), and each segment's compiled law is the
    slice's GasPiston with that core, entry by entry (A_off, the condensed stop A_liq, crush)."""
    from continuum.solid.channel import SegmentPistons
    data = lif()
    beam = paper_beam()
    th = core_thermo(data, solid_material(data))
    r1e = lambda z: beam.r_beam(z) / math.sqrt(math.log(2.0))      # noqa: E731
    pb = ChannelProblem(material=solid_material(data), piston=piston_params(data), r_1e=r1e, hot_channel=th,
                        xi=beam.xi_axis, z_max=60e-6, r_out=40e-6)
    z = np.array([0.0, 21e-6, 60e-6])
    rw = pb.r_wall(z)
    for zz, r in zip(z, rw):
        c = HotChannel.gaussian(th, float(beam.xi_axis(zz)), float(r1e(zz)))
        assert r == c.r_core
    assert np.all((rw > 0.52e-6) & (rw < 0.56e-6))
    cores = pb.cores(z, 8)
    seg = SegmentPistons(pb.piston, beam.xi_axis(z), rw, z, data_rho0(data), cores=cores)
    for k, zz in enumerate(z):
        ref = GasPiston(pb.piston, xi=float(beam.xi_axis(zz)), r_b=float(rw[k]), z=float(zz),
                        rho_material=data_rho0(data), core=cores[k])
        assert np.array_equal(seg.PP[k], ref.as_array())
        assert ref.A_off > 0 and ref.A_liq > ref.core.A0 and ref.crush and ref.armed
    assert seg.describe()["contract"] == "hot channel (deposition profile)"


def data_rho0(data):
    return solid_material(data).rho0


@pytest.mark.parametrize("kw, quantity", [
    (dict(r_wall=0.5e-6), "ChannelProblem.r_wall"),                     # a wall given with the profile
    (dict(hot_channel=None), "ChannelProblem.r_1e"),                    # a profile without the hot channel
    (dict(r_1e=None), "ChannelProblem.hot_channel"),                    # the hot channel without its profile
    (dict(r_1e=-1.0), "ChannelProblem.r_1e"),
    (dict(piston=PrescribedPressure(lambda t: 1e9)), "ChannelProblem.piston"),
    (dict(xi=1e9), "ChannelProblem.xi"),                                # 1 kJ/cm³ melts nothing completely
])
def test_bad_hot_channel_combinations_are_one_line_errors(kw, quantity):
    from continuum.solid.channel import mesh_nodes
    data = lif()
    args = dict(material=solid_material(data), piston=piston_params(data), r_1e=0.35e-6,
                hot_channel=core_thermo(data, solid_material(data)), xi=3.3e11, z_max=1e-6, r_out=10e-6)
    args.update(kw)
    with pytest.raises(InputError) as e:
        mesh_nodes(ChannelProblem(**args), ChannelSettings())      # the mesh evaluates the wall r_m(z)
    assert e.value.quantity == quantity and "\n" not in str(e.value)


def test_tail_heating_is_the_slices_cell_average_and_keeps_the_deposited_energy():
    """At t = 0 the cells outside r_m hold the mean of ξ(r) over their radial extent (exact integral):
    on a strip the cell energies equal the slice's cell averages, and the tail's energy per unit
    length is ∫_{r_m}^{r_out} ξ dA = π a² ξ_melt (e^{−r_m²/a²} ξ_a = ξ_melt) to round-off — what the
    channel's matter (r < r_m) does not hold. A state variable and an energy: IE at t = 0 is the
    energy balance's zero (piston work 0 = KE 0 + IE 0)."""
    from continuum.solid.channel import MeridianOperators, SegmentPistons, _tail_heating, _wall_segments, mesh_nodes
    from meshes.channel import WALL_TAG, meridian_mesh
    data = lif()
    sp = slice_at(Z390, data, 1e-9)
    pb, hz = strip_of(sp, 4.0, 1e-9)
    mat = pb.material
    nodes, _ = mesh_nodes(pb, ChannelSettings(n_wall=4.0, grading=1.06, h_max=1e-6, h_surf=0.999 * hz, grading_z=1.0))
    ops = MeridianOperators(meridian_mesh(MPI.COMM_SELF, nodes), mat.rho0)
    seg, _w = _wall_segments(ops, WALL_TAG, False)
    Xm = 0.5 * (ops.X[seg[:, 0]] + ops.X[seg[:, 1]])
    cores = pb.cores(Z390 + Xm[:, 1], 8)
    law = SegmentPistons(pb.piston, np.full(len(Xm), sp.xi), Xm[:, 0], Z390 + Xm[:, 1], mat.rho0, cores=cores)
    state = mat.init_state(ops.n_cells * ops.n_pt)
    e0 = np.asarray(state["e"], float).copy()
    _tail_heating(mat, state, ops, ops.X, Xm, law.laws, ops.n_pt)
    de = np.asarray(state["e"], float) - e0
    E_row = float(np.dot(ops.W * mat.rho0, de)) / hz
    core = cores[0]
    a2 = sp.r_1e ** 2
    E_tail = math.pi * a2 * sp.xi * (math.exp(-core.r_core ** 2 / a2) - math.exp(-sp.r_out ** 2 / a2))
    assert E_row == pytest.approx(E_tail, rel=1e-9)
    assert E_tail == pytest.approx(math.pi * a2 * sp.hot_channel.xi_melt, rel=1e-9)
    # the wall cell: the slice's cell average over [r_m, r_m + h]
    R = np.unique(np.round(ops.X[:, 0], 15))
    e_wall = core.annulus_energy(R[0], R[1]) / (mat.rho0 * math.pi * (R[1] ** 2 - R[0] ** 2))
    assert float(np.max(de)) == pytest.approx(e_wall, rel=1e-6)
    assert e_wall * mat.rho0 < sp.hot_channel.xi_melt                   # below complete melting outside r_m


def test_closed_column_with_the_hot_channel_is_the_segment_law():
    """The gas column with the hot channel carries E_drive in the area open to the vapour, A − A_off:
    closed at the mouth (rollers, a z-invariant strip at 390 µm, no unloading) it drives the wall as
    the per-segment hot-channel law does, to round-off over 1.5 ns (a 3-fold expansion; the condensed
    stop acts in both from t = 0). Its initial energy per length is E_drive."""
    from dataclasses import replace
    data = lif()
    sp = slice_at(Z390, data, 1.5e-9)
    out = {}
    for col in (False, True):
        pb, hz = strip_of(replace(sp, piston=replace(sp.piston, unloading=False)), 4.0, 1.5e-9, gas_column=col)
        out[col] = run_channel(pb, ChannelSettings(n_wall=4.0, h_surf=0.999 * hz, grading_z=1.0, h_max=1e-6,
                                                   n_history=100))
    a, b = out[False], out[True]
    rb_ = np.interp(a.t, b.t, b.r_wall[:, 0])
    assert np.max(np.abs(rb_ - a.r_wall[:, 0])) / np.max(a.r_wall[:, 0]) < 1e-9
    core = HotChannel.gaussian(sp.hot_channel, sp.xi, sp.r_1e)
    p = b.info["piston"]
    assert p["gas_energy0_J"] == pytest.approx(core.E_drive * hz, rel=1e-12)
    assert p["vented_mass_kg"] == 0.0
    assert a.r_wall[-1, 0] > 2.5 * core.r_core


# ---------------------------------------------------------------- the strip reproduces the slice
def test_strip_reproduces_slice_390um_hot_channel_first_3ns():
    """ξ2 at 390 µm on the end-state hot channel (wall at r_m = 0.53 µm, E_drive gas with A_off, the
    condensed stop, the tail heating), 8 elements per r_m, to 3 ns (the 3.6-fold expansion):

    * the intact crystal rate independent (η = 0): the strip follows the slice to 1e-3 of r_max
      (measured 1.0e-4) and both close the energy balance to 1 % (measured 0.19 % / 0.18 %);
    * the shipped Bingham η = 100 Pa s: to 1 % (measured 0.48 %; not isolated, docs/CHANNEL.md) and the
      energy balance within 1 % (measured 0.23 %, the slice's 0.30 %; 1.10 % while the general 3×3
      path dissipated by backward Euler where the diagonal path is trapezoidal)."""
    sl, ch = _pair(3e-9, viscosity=False)
    rc = np.interp(sl.t, ch.t, ch.r_wall[:, 0])
    assert np.max(np.abs(rc - sl.r_wall)) / sl.r_max < 1e-3
    assert ch.r_max[0] > 3.5 * ch.X_wall[0, 0]
    assert ch.energy["balance_error"] < 0.01 and sl.energy["balance_error"] < 0.01
    assert ch.info["piston"]["contract"] == "hot channel (deposition profile)"
    sl, ch = _pair(3e-9, viscosity=True)
    rc = np.interp(sl.t, ch.t, ch.r_wall[:, 0])
    assert np.max(np.abs(rc - sl.r_wall)) / sl.r_max < 0.01
    assert ch.energy["mechanical_error"] < 0.01
    assert ch.energy["balance_error"] < 0.006


@pytest.mark.slow
def test_strip_reproduces_slice_390um_hot_channel_through_the_maximum():
    """As above to 14 ns, through the maximum and the start of the recollapse (η = 0): r(t) within 1 %
    of r_max, the energy balance within 1 %."""
    sl, ch = _pair(14e-9, viscosity=False)
    rc = np.interp(sl.t, ch.t, ch.r_wall[:, 0])
    assert np.max(np.abs(rc - sl.r_wall)) / sl.r_max < 0.01
    assert sl.t_rmax < 13e-9 and sl.r_wall[-1] < 0.99 * sl.r_max     # the recollapse has begun
    assert ch.energy["balance_error"] < 0.01


# ---------------------------------------------------------------- the stage's wiring
@pytest.mark.parametrize("profile", [True, False])
def test_stage_builds_the_hot_channel_with_the_deposition_profile(profile):
    """`[effects] deposition_profile` (the slice's switch, on by default) selects the contract: on, the
    problem carries the material's CoreThermo and r_1e(z) = r_b(z)/√ln 2 and its wall is r_m(z); off,
    the wall is the beam radius r_b(z) and the old top-hat law. The run records which one it used."""
    from coupling.scene import resolve
    from coupling.stages.channel import _beam, channel_problem, channel_settings
    from coupling.stages.slice import _piston
    from continuum.solid.channel import MeltRadius
    sc = resolve({"run": {"outputs": ["channel"]},
                  "beam": {"pulse_energies": ["81 uJ"], "spot_fwhm": "0.41 um", "photon_energy": "9 keV", "m2": 3.0,
                           "attenuation_length": "475 um"},
                  "material": {"name": "LiF"}, "effects": {"deposition_profile": profile},
                  "channel": {"depth": "1 um", "outer_radius": "4 um", "t_end": "0.02 ns", "preset": "fast",
                              "field_times": [], "n_history": 10, "rezone": False}})
    mat = load_material("LiF")
    beam = _beam(sc, mat)
    pb = channel_problem(sc, beam, mat, _piston(sc, mat, None))
    if profile:
        assert isinstance(pb.r_wall, MeltRadius) and pb.hot_channel is not None
        assert pb.r_1e(21e-6) * math.sqrt(math.log(2.0)) == pytest.approx(float(beam.r_beam(21e-6)), rel=1e-14)
        assert pb.r_wall(0.0) > 2.5 * float(beam.r_beam(0.0))            # r_m ≈ 0.55 µm against r_b 0.205 µm
    else:
        assert pb.r_wall == beam.r_beam and pb.hot_channel is None
    res = run_channel(pb, channel_settings(sc))
    want = "hot channel (deposition profile)" if profile else "top-hat gas in the beam radius"
    assert res.info["piston"]["contract"] == want
    assert ("hot_channel_surface" in res.info["piston"]) == profile
