"""The (r, z) channel's gas column at the end of a hot-channel run: pressure, density, the ideal-gas
temperature of the γ-gas (LiF monomer 25.94 g/mol, dimer Li2F2 51.88 g/mol) and the Clausius–Clapeyron
saturation pressure from the 1-atm boiling point 1946 K (CRC) with Δ_vap H = 147 kJ/mol (the hot
channel's numbers, continuum/data/lif.toml), at a few depths (docs/CHANNEL.md, "What holds the wall
out"). A diagnostic: the scene with the tensor viscosity and the rezone stopped after 0.56 ns.

    OMP_NUM_THREADS=1 NUMBA_NUM_THREADS=1 .venv/bin/python benchmarks/channel_column_state.py
"""
from mpi4py import MPI
import numpy as np, math
from coupling.scene import load_scene
from coupling.stages.channel import run_scene
import continuum.solid.channel as C
keep = {}
_d = C.ColumnPistons.describe
def desc(self):
    keep["rho"] = self.col.q[:, 0] / self.col.A; keep["p"] = self.col.p.copy(); keep["dz"] = self.col.dz.copy()
    keep["gamma"] = self.col.gamma
    return _d(self)
C.ColumnPistons.describe = desc
for tend in ("5 ns", "15 ns"):
    sc = load_scene("scenes/channel.toml", [f"channel.t_end={tend}", "channel.field_times=[]", "channel.shear_viscosity=tensor",
                                            "effects.deposition_profile=true"])
    res, _ = run_scene(sc, settings_over={"rezone_until": 0.56e-9})
    z = np.cumsum(keep["dz"]) - 0.5 * keep["dz"]
    R = 8.314462618
    print("t_end", tend, "gamma", keep["gamma"])
    for zz in (1e-6, 5e-6, 10e-6, 21e-6, 40e-6, 59e-6):
        k = int(np.argmin(abs(z - zz)))
        rho, p = keep["rho"][k], keep["p"][k]
        T1, T2 = p * 25.94e-3 / (rho * R), p * 51.88e-3 / (rho * R)
        # saturation pressure by Clausius-Clapeyron from the 1-atm boiling point 1946 K (CRC), dH_vap 147 kJ/mol
        ps = lambda T: 101325.0 * math.exp(147e3 / R * (1 / 1946.0 - 1 / T))
        print(f"  z {z[k]*1e6:.1f} um: p {p/1e6:.1f} MPa rho {rho:.1f} kg/m3  T(monomer) {T1:.0f} K p_sat {ps(T1)/1e6:.2f} MPa | T(dimer) {T2:.0f} K p_sat {ps(T2)/1e6:.2f} MPa")
