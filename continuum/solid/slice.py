r"""Depth-slice cavity model: 1D radial (cylindrical, plane strain in z) finite-strain dynamics.

Equations (total Lagrangian, reference radius R, current radius r = R + u(R, t), per unit length):

* Kinematics: F = diag(∂r/∂R, r/R, 1) (radial, hoop, axial stretches), J = det F.
* Momentum (weak form, test function w, reference density ρ0):

  .. math:: \int \rho_0\,\ddot u\,w\,2\pi R\,dR + \int \big(P_{rr}\,w' + P_{\theta\theta}\,w/R\big)\,2\pi R\,dR
            = 2\pi r_w\,p_{cav}(t, r_w)\,w(R_b) - 2\pi r_o\,\rho_0 c_L\,\dot u(R_o)\,w(R_o)

  with the first Piola stress P = J (σ − q I) F^{-T} (diagonal), σ the Cauchy stress returned by the
  problem's ONE material model (``continuum.material.MaterialModel``, or a test model) and q the
  artificial viscosity (``continuum.solid.viscosity``). The cavity pressure is a follower load on
  the current wall (the problem's law, ``continuum.solid.piston``); the outer boundary is a
  Lysmer–Kuhlemeyer dashpot ρ0 c_L v (Lysmer & Kuhlemeyer 1969), c_L² = (K_S + 4G/3)/ρ0, which
  absorbs normally incident longitudinal waves, in parallel with the static stiffness of the
  elastic exterior (σ_rr = −2G u/r, Lamé), so that neither the wave nor the quasi-static far field
  is reflected (its work is booked as boundary outflow). ρ0, K_S and G are the material model's
  (``material.rho0``, ``.K_S``, ``.G``): the inertia, the impedance and the constitutive update
  see one material.
* Discretisation: P1 elements on a gmsh-graded mesh (``meshes.radial``), one-point (midpoint)
  quadrature (a constant-strain hydrocode element), lumped mass. DOLFINx assembles, once per mesh,
  the strain–displacement operators B_r (w', weighted), B_θ (w/R, weighted), the quadrature
  weights and the lumped mass, all as compiled forms. With one point per P1 cell these operators
  are bidiagonal; their two bands are extracted once and applied in the time loop by small numba
  kernels (kinematics, viscosity, B^T P forces, step size; tested against the numpy reference),
  plus the compiled constitutive update (no Python loop over cells).
* Two time loops behind ``SolverSettings.kernel`` (same step, tested equal to round-off):
  ``"reference"`` — Python drives every step (``MaterialModel.update``, ``GasPiston``, numpy
  energy bookkeeping: the slow, obviously-right path); ``"fused"`` — one compiled numba loop
  (``continuum.solid._slice_kernel.advance``) runs the same step for many steps per call (kinematics,
  viscosity, the material point kernel, forces, piston law, dashpot, work terms, wave speed, step
  size, history samples) and hands back to Python only for field output and rezoning.
  ``"auto"`` (default) takes the fused loop for the real material and the gas piston, the
  reference loop for the verification problems (test material / prescribed pressure law).
* Time integration: explicit central differences (leapfrog), adaptive CFL step
  dt = cfl · min_e h_e / (c_e + viscous signal speed), also bounded by the piston stiffness on the
  wall node and by a growth limit of 10 % per step; the run starts at 5 % of the CFL step (the
  shocked wave speed is several times c at rest). The wave speed is evaluated every step during
  the shock stage (t < t_shock) and every ``sound_every`` steps afterwards with a 5 % margin.
* Wall-element thinning: the Lagrangian wall elements thin as ∝ R/r when the cavity grows, which
  would shrink the explicit step by the expansion ratio. The mesh is *rezoned in the reference
  configuration*: when the smallest current element is below ``rezone_ratio`` times its initial
  size, new reference nodes R' are chosen so that the current element sizes follow the initial
  grading law again; displacement and velocity are interpolated (r(R) is continuous), and every
  quadrature-point state variable is remapped by exact mass-weighted overlap averages
  (conservative for internal energy, damage, plastic strain ...); the stored shear energy of the
  averaged b_e, G|dev ε_e|², is below the average of the old ones, and the difference goes to the EOS
  energy as heat (total e is kept); F is recomputed from the new nodes.
  The kinetic-energy change of each remap is booked in the energy balance (``energy['remap']``).
* Energy balance (reported, ``continuum.solid.energy``): piston work (+ heat conducted into the
  solid) = kinetic + internal (material e, incl. dissipated heat and viscous work) + dashpot outflow
  + damping + remap term.
* The hot channel (``SliceProblem.hot_channel``, ``continuum.solid.hotcore``): with ``r_1e`` the
  deposition is the Gaussian of Eq. 4 across the beam; the completely molten matter is the channel
  (the wall starts at its edge r_m), the tail heats the crystal at t = 0; the channel's vapour drives
  the γ-law piston and its condensed volume is the stop the recollapsing wall lands on.
* The slow stage (``SliceProblem.slow``, :func:`_march_with_heat`): heat conduction with latent heat
  (``continuum.solid.thermal``) coupled to the solid from t = 0; after the mechanical stage the solid
  is advanced quasi-statically (dynamic relaxation) while the channel cools, cavitates (or is fed by
  the melt above) and freezes. r_final is then the open void when everything has frozen. The model,
  its data and its choices: ``docs/ENDSTATE.md``.

The problem (``SliceProblem``) and the solver settings (``SolverSettings``) are
``continuum.solid.problem``; inputs are plain numbers (no beam, no scene) and bad ones raise
``xcav.errors.InputError`` naming the problem's field. The formulation (B operators, material
coupling, viscosity, piston as follower load) is written on full 3×3 tensors so that the same
material and piston serve a 2D (r, z) channel model. No material number is set here: they are the
material model's (``continuum/data/<material>.toml``) and the piston law's.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import math
import time as _time

import numpy as np

from xcav.errors import InputError, SolverError

from continuum.solid.energy import energy_balance
from continuum.solid.piston import cavity_law
from continuum.solid.problem import SliceProblem, SolverSettings


def _get_kernels():
    """numba kernels of the reference loop's per-step work: kinematics, viscosity, forces, step
    size (same arithmetic as RadialOperators.grad/force + continuum.solid.viscosity; tested)."""
    from continuum.solid import _slice_kernel as sk
    return sk.kin, sk.visc, sk.force, sk.dtmin


@dataclass
class SliceResult:
    t: np.ndarray
    r_wall: np.ndarray
    v_wall: np.ndarray
    p_wall: np.ndarray
    energy: dict
    r_final: float         # void-equivalent cavity radius at t_end (cavity_radius); r_wall[-1] = innermost node
    r_max: float
    t_rmax: float
    damage_radius: float
    melt_radius: float
    fields: list = field(default_factory=list)
    info: dict = field(default_factory=dict)
    r_cavity: np.ndarray | None = None   # void-equivalent cavity radius at the history times (cavity_radius)
    r_damage: np.ndarray | None = None   # damage radius reached by the history times (running maximum)

    def damage_radius_at(self, t: float) -> float:
        """The damage radius reached by time t (the paper's Fig. 4 E2/E3 show it at 1.75 ns)."""
        k = int(np.searchsorted(self.t, t, side="right")) - 1
        return float(self.r_damage[max(k, 0)])


class RadialOperators:
    """DOLFINx forms of the radial slice, compiled once; re-assembled after a rezone."""

    def __init__(self, mesh_data, rho0: float):
        from mpi4py import MPI  # noqa: F401  (mpi4py before dolfinx)
        import basix.ufl
        import dolfinx.fem as fem
        import ufl
        self.mesh = mesh = mesh_data.mesh
        self.V = V = fem.functionspace(mesh, ("Lagrange", 1))
        Qe = basix.ufl.quadrature_element(mesh.basix_cell(), value_shape=(), degree=1)
        self.Q = Q = fem.functionspace(mesh, Qe)
        u, w = ufl.TrialFunction(V), ufl.TestFunction(V)
        q = ufl.TestFunction(Q)
        x = ufl.SpatialCoordinate(mesh)[0]
        dxq = ufl.dx(metadata={"quadrature_degree": 1})
        two_pi = 2.0 * math.pi
        self._a_r = fem.form(q * u.dx(0) * two_pi * x * dxq)          # (Q x V) weighted w'
        self._a_t = fem.form(q * u * two_pi * dxq)                    # (Q x V) weighted w/R
        self._l_w = fem.form(q * two_pi * x * dxq)                    # quadrature weights 2πR w
        self._l_x = fem.form(q * x * two_pi * x * dxq)                # R at the point × weight
        self._l_m = fem.form(rho0 * w * two_pi * x * ufl.dx)          # lumped mass (row sums)
        gx = mesh.geometry.x[:, 0]
        self.g_order = np.argsort(gx)                                 # geometry nodes by radius
        self.assemble()

    def assemble(self):
        import dolfinx.fem as fem
        Ar = fem.assemble_matrix(self._a_r).to_scipy().tocsr()
        At = fem.assemble_matrix(self._a_t).to_scipy().tocsr()
        W = fem.assemble_vector(self._l_w).array.copy()
        XW = fem.assemble_vector(self._l_x).array.copy()
        M = fem.assemble_vector(self._l_m).array.copy()
        xdof = self.V.tabulate_dof_coordinates()[:, 0]
        vperm = np.argsort(xdof)
        Rq = XW / W
        qperm = np.argsort(Rq)
        Br = Ar[qperm][:, vperm].tocsr()
        Bt = At[qperm][:, vperm].tocsr()
        # P1 + one point per cell: cell k couples nodes k, k+1 only -> keep the two bands
        n = Br.shape[0]
        k = np.arange(n)
        self.br0, self.br1 = np.asarray(Br[k, k]).ravel(), np.asarray(Br[k, k + 1]).ravel()
        self.bt0, self.bt1 = np.asarray(Bt[k, k]).ravel(), np.asarray(Bt[k, k + 1]).ravel()
        if abs(Br.nnz - 2 * n) > 0 or abs(Bt.nnz - 2 * n) > 0:
            raise RuntimeError("radial operators are not bidiagonal (mesh not a simple chain?)")
        self.W = W[qperm]
        self.Rq = Rq[qperm]
        self.M = M[vperm]
        self.R = xdof[vperm]

    def grad(self, u):
        """(∂u/∂R, u/R) at the quadrature points (B u divided by the weights)."""
        return ((self.br0 * u[:-1] + self.br1 * u[1:]) / self.W,
                (self.bt0 * u[:-1] + self.bt1 * u[1:]) / self.W)

    def force(self, Prr, Ptt):
        """B_r^T P_rr + B_θ^T P_θθ (internal nodal forces)."""
        a0 = self.br0 * Prr + self.bt0 * Ptt
        a1 = self.br1 * Prr + self.bt1 * Ptt
        f = np.zeros(len(a0) + 1)
        f[:-1] = a0
        f[1:] += a1
        return f

    def move_reference(self, R_new: np.ndarray):
        """Put the (sorted) reference nodes at R_new and re-assemble."""
        self.mesh.geometry.x[self.g_order, 0] = R_new
        self.assemble()


def _remap_cell_fields(R_old, R_new, arrays: dict) -> dict:
    """Exact mass-weighted (dm ∝ R dR) overlap averages of piecewise-constant cell fields."""
    phi_old = 0.5 * (R_old**2 - R_old[0]**2)
    phi_new = 0.5 * (np.clip(R_new, R_old[0], R_old[-1])**2 - R_old[0]**2)
    dphi_old = np.diff(phi_old)
    dphi_new = np.diff(phi_new)
    out = {}
    for k, a in arrays.items():
        if not isinstance(a, np.ndarray) or a.ndim == 0 or a.shape[0] != len(dphi_old):
            out[k] = a
            continue
        dtype = a.dtype
        flat = a.reshape(a.shape[0], -1).astype(float)
        G = np.vstack([np.zeros((1, flat.shape[1])), np.cumsum(flat * dphi_old[:, None], axis=0)])
        Gn = np.column_stack([np.interp(phi_new, phi_old, G[:, j]) for j in range(flat.shape[1])])
        avg = np.diff(Gn, axis=0) / dphi_new[:, None]
        avg = avg.reshape((len(dphi_new),) + a.shape[1:])
        if dtype == bool:
            avg = avg > 0.5
        elif np.issubdtype(dtype, np.integer):
            avg = np.rint(avg).astype(dtype)
        out[k] = avg
    return out


def _diag_F(Frr, Ftt, out):
    out[:, 0, 0] = Frr
    out[:, 1, 1] = Ftt
    out[:, 2, 2] = 1.0
    return out


def _select_kernel(st: SolverSettings, mat, piston) -> str:
    """'fused' (compiled time loop) or 'reference' (Python-driven loop), from st.kernel."""
    from continuum.material import MaterialModel
    from continuum.solid.piston import GasPiston
    # the fused loop compiles the ONE material model and the gas-piston law; a test material
    # or a prescribed pressure law runs on the reference loop
    fusable = type(mat) is MaterialModel and type(piston) is GasPiston
    if st.kernel == "fused" and not fusable:
        raise InputError("SolverSettings.kernel", st.kernel,
                         "'fused' needs continuum.material.MaterialModel and the gas piston (PistonParams); "
                         "use 'auto' or 'reference'")
    if st.kernel == "reference" or not fusable:
        return "reference"
    return "fused"


def run_slice(problem: SliceProblem, settings: SolverSettings | None = None, comm=None) -> SliceResult:
    """Run one depth slice; see the module docstring for the equations.

    ``settings.kernel`` chooses the time loop: the fused compiled loop
    (``continuum.solid._slice_kernel``) or the Python-driven reference loop; both run the same
    step (tested equal)."""
    from mpi4py import MPI
    from meshes.radial import radial_mesh
    comm = MPI.COMM_SELF if comm is None else comm
    pb, st = problem, (SolverSettings() if settings is None else settings)
    t_wall0 = _time.perf_counter()
    mat = pb.material
    r_b, xi = pb.r_wall0, pb.xi
    rho0 = mat.rho0
    core = _hot_channel(pb, st.slow.core_rings)
    if core is False:
        return _no_channel(pb, t_wall0)
    if core is not None:
        r_b = core.r_core
        if not (pb.r_out > 1.5 * r_b):
            raise InputError("SliceProblem.r_out", pb.r_out,
                             f"an outer radius > 1.5 x the hot channel's radius ({r_b:.3g} m)")
    piston = cavity_law(pb.piston, xi=xi, r_b=r_b, z=pb.depth, rho_material=rho0, core=core)
    kernel = _select_kernel(st, mat, piston)
    K, G = mat.K_S, mat.G
    c_outer = math.sqrt((K + 4.0 * G / 3.0) / rho0)

    h_wall = st.h_wall if st.h_wall is not None else r_b / st.n_wall
    md = radial_mesh(comm, r_b, pb.r_out, h_wall, st.grading, st.h_max)
    ops = RadialOperators(md, rho0)
    s = _Run(pb=pb, st=st, ops=ops, mat=mat, piston=piston, rho0=rho0, G=G, c_outer=c_outer, r_b=r_b,
             core=core)
    # inertia of the dynamics: the true mass, scaled by SlowSettings.mass_scale in the quasi-static
    # slow stage (the step and the dashpot impedance then grow by its square root)
    s.M_dyn, s.dt_scale, s.damping = ops.M, 1.0, st.damping
    s.R = R = ops.R.copy()
    n_node, n_q = len(R), len(ops.W)
    s.h_init = np.diff(R)                          # target current element sizes after a rezone
    s.h_ref = s.h_init.copy()                      # reference element lengths (change on rezone)
    s.h_target = s.h_init.copy()                   # current sizes right after the last rezone
    s.r_last_rezone = r_b
    s.R0_span = R[-1] - R[0]

    s.use_visc = bool(pb.artificial_viscosity)
    s.state = state = mat.init_state(n_q)
    if core is not None and core.profile == "gaussian":
        # the tail of the profile heats the crystal outside the hot channel, isochorically at t = 0
        # (cell averages of ξ(r) = ξ_a exp(−r²/a²), exact integrals: the deposited energy is kept)
        E_cell = core.annulus_energy(R[:-1], R[1:])
        mat.set_energy(state, E_cell / (rho0 * math.pi * (R[1:] ** 2 - R[:-1] ** 2)))
    s.e_ref = state["e"].copy()                    # internal energy at t = 0 (energy balance zero)
    s.u = u = np.zeros(n_node)
    v = np.zeros(n_node)                           # velocity at half steps
    s.F = _diag_F(np.ones(n_q), np.ones(n_q), np.zeros((n_q, 3, 3)))
    s.Frr, s.Ftt = np.ones(n_q), np.ones(n_q)
    s.div_v = np.zeros(n_q)
    s.sig = np.zeros((n_q, 3, 3))
    s.qv = np.zeros(n_q)

    # initial state: stress-free (or the heated tail's thermal pressure), cavity pressure at t = 0
    s.t = 0.0
    s.sig = np.array(state["sigma"], dtype=float) if "sigma" in state else np.zeros((n_q, 3, 3))
    s.f_int = ops.force(s.sig[:, 0, 0], s.sig[:, 1, 1])
    s.f_ext, p_w = s.ext_force(piston, 0.0, u, v)
    s.a = a = (s.f_ext - s.f_int) / ops.M
    if pb.outer_bc == "fixed":
        a[-1] = 0.0

    # time step
    s.c_q = c_q = np.ascontiguousarray(mat.sound_speed(state), dtype=float)
    h_cur = np.diff(R + u)
    # the first steps see the shocked state (wave speed several times c at rest): start small
    # and let the 10 %/step growth limit bring dt up to the CFL value
    s.dt = dt = 0.05 * st.cfl * float(np.min(h_cur / c_q))
    t_end = pb.t_end
    if t_end is None:
        t_un = piston.t_unloaded
        t_end = (t_un + pb.t_relax) if t_un is not None and math.isfinite(t_un) else 40e-9
    s.t_end = t_end
    s.out_times = sorted(pb.output_times)
    s.fields = []
    s.dt_hist = t_end / st.n_history
    s.hist = {"t": [0.0], "r": [R[0]], "v": [0.0], "p": [p_w], "KE": [0.0], "IE": [0.0], "Wp": [0.0],
              "Wout": [0.0], "Wdamp": [0.0], "Wint": [0.0], "remap": [0.0], "rcav": [R[0]], "rdmg": [0.0]}
    s.next_hist = s.dt_hist
    s.W_p = s.W_out = s.W_damp = s.W_int = s.E_remap = 0.0
    s.r_max, s.t_rmax = R[0], 0.0
    s.melt_r_max = 0.0
    s.damage_r_max = 0.0
    s.n_steps = s.n_rezone = 0
    s.stop_msg = None
    setup = _time.perf_counter() - t_wall0

    # half-step velocity start: v^{1/2} = v^0 + dt/2 a^0
    s.v = v + 0.5 * dt * a
    s.kernel = kernel
    s.Q_heat = 0.0                                 # heat conducted into the solid (slow stage), J/m
    s.slow_info = None
    if pb.slow is not None:
        _march_with_heat(s)
    elif kernel == "fused":
        _march_fused(s)
    else:
        _march_reference(s)
    s.timers["setup"] = setup

    hist = s.hist
    for k in hist:
        hist[k] = np.asarray(hist[k])
    energy = energy_balance(piston_work=hist["Wp"], kinetic=hist["KE"], internal=hist["IE"],
                            boundary_outflow=hist["Wout"], damping=hist["Wdamp"], stress_work=hist["Wint"],
                            remap=hist["remap"], heat_in=hist.get("Q"))
    wall = _time.perf_counter() - t_wall0
    info = {"n_steps": s.n_steps, "n_rezone": s.n_rezone, "n_elements": n_node - 1, "wall_time_s": wall,
            "timers_s": s.timers, "kernel": kernel, "r_b": r_b, "xi": xi, "t_end": t_end,
            "stopped": s.stop_msg, "piston": piston.describe(), "h_wall": h_wall, "slow": s.slow_info,
            "effects": {**{k: bool(v) for k, v in getattr(mat, "effects", {}).items()},
                        "viscosity": s.use_visc, "unloading": bool(getattr(getattr(piston, "p", None),
                                                                           "unloading", False))}}
    # the last history sample is the end state (both loops record it)
    info["r_wall_node_end"] = float(hist["r"][-1])
    return SliceResult(t=hist["t"], r_wall=hist["r"], v_wall=hist["v"], p_wall=hist["p"], energy=energy,
                       r_final=float(hist["rcav"][-1]), r_max=float(s.r_max), t_rmax=float(s.t_rmax),
                       damage_radius=s.damage_r_max, melt_radius=s.melt_r_max, fields=s.fields, info=info,
                       r_cavity=hist["rcav"], r_damage=hist["rdmg"])


class _Run:
    """The state of one slice run shared by the set-up, the two time loops and the rezone."""

    def __init__(self, **kw):
        self.__dict__.update(kw)

    def ext_force(self, pressure, t, u_, v_):
        """Nodal external force (piston on the wall node, outer boundary) and the wall pressure."""
        R = self.R
        r_w = R[0] + u_[0]
        p = pressure(t, r_w)
        f = np.zeros(len(u_))
        f[0] = 2.0 * math.pi * r_w * p
        if self.pb.outer_bc == "dashpot":
            # Lysmer dashpot (high-frequency limit) + the static stiffness of the elastic exterior
            # r > r_o (Lamé: σ_rr = −2G u/r): exact in both limits for the radial P wave
            r_o = R[-1] + u_[-1]
            # (the impedance grows with the inertia's scaling; the product in the compiled loop's order)
            f[-1] = -2.0 * math.pi * r_o * (self.rho0 * (self.c_outer * self.dt_scale) * v_[-1]
                                            + 2.0 * self.G * u_[-1] / r_o)
        return f, p

    def rezone(self, pressure, r_w):
        """Rezone in the reference configuration (see the module docstring) and book the
        kinetic-energy change; updates the run state (R, u, v, F, sig, q, forces, dt ...)."""
        st, ops, state, mat = self.st, self.ops, self.state, self.mat
        v = self.v
        KE_before = 0.5 * float(np.dot(self.M_dyn, v**2))
        R_old = self.R
        R, u, v, F, sig, qv, f_int = _rezone(ops, self.R, self.u, v, state, self.sig, self.qv, self.h_init,
                                             self.R0_span, mat)
        # the energy balance's zero (the initial internal energy, not uniform when the deposition's
        # tail heated the crystal) moves with the mass, like every cell field
        self.e_ref = np.ascontiguousarray(_remap_cell_fields(R_old, R, {"e": self.e_ref})["e"])
        # the lumped mass was re-assembled: the dynamics' (possibly scaled) inertia follows it
        self.M_dyn = ops.M * (self.dt_scale ** 2) if self.dt_scale != 1.0 else ops.M
        self.R, self.u, self.v, self.F, self.sig, self.qv, self.f_int = R, u, v, F, sig, qv, f_int
        self.Frr, self.Ftt = np.ascontiguousarray(F[:, 0, 0]), np.ascontiguousarray(F[:, 1, 1])
        self.h_ref = np.diff(R)
        self.h_target = self.h_ref * F[:, 0, 0]
        self.r_last_rezone = r_w
        KE_after = 0.5 * float(np.dot(self.M_dyn, v**2))
        # total energy is kept: kinetic energy lost by the velocity interpolation becomes
        # heat where the kinetic energy was (the usual ALE remap correction); booked below
        dKE = KE_before - KE_after
        ke_cell = 0.5 * (v[:-1]**2 + v[1:]**2) * ops.W * self.rho0
        tot = float(ke_cell.sum())
        if tot > 0:
            de_heat = dKE * ke_cell / tot / (ops.W * self.rho0)
            for key in ("e", "e_v"):      # e_v: the EOS part of e, if the model keeps it
                if key in state:
                    state[key] = state[key] + de_heat
        self.E_remap += dKE
        self.n_rezone += 1
        self.f_ext, _ = self.ext_force(pressure, self.t, u, v)
        self.a = (self.f_ext - f_int) / self.M_dyn
        self.c_q = np.ascontiguousarray(mat.sound_speed(state), dtype=float)
        self.dt = min(self.dt, st.cfl * float(np.min(np.diff(R + u) / self.c_q)))

    def snapshot(self, v_int):
        self.out_times.pop(0)
        self.fields.append(_fields_snapshot(self.t, self.R, self.u, v_int, self.ops, self.sig, self.state,
                                            self.rho0))


def _march_reference(s: _Run):
    """The reference time loop: Python drives every step (the slow, obviously-right path)."""
    pb, st, ops, mat, piston, state = s.pb, s.st, s.ops, s.mat, s.piston, s.state
    rho0, r_b, t_end, use_visc = s.rho0, s.r_b, s.t_end, s.use_visc
    cq, cl = st.viscosity
    R, u, v, a, F, Frr, Ftt = s.R, s.u, s.v, s.a, s.F, s.Frr, s.Ftt
    Frr_o, Ftt_o = np.ones(len(Frr)), np.ones(len(Frr))
    div_v, sig, qv, c_q, f_int, f_ext = s.div_v, s.sig, s.qv, s.c_q, s.f_int, s.f_ext
    h_ref, h_target, t, dt, n_steps = s.h_ref, s.h_target, s.t, s.dt, s.n_steps
    hist, out_times = s.hist, s.out_times
    W_p, W_out, W_damp, W_int = s.W_p, s.W_out, s.W_damp, s.W_int
    M, damping = s.M_dyn, s.damping
    k_kin, k_visc, k_force, k_dt = _get_kernels()
    band = {"h": h_ref} if getattr(mat, "crack_band", False) else {}  # the crack band's cell sizes
    timers = s.timers = {"assembly": 0.0, "constitutive": 0.0, "other": 0.0}
    tp = _time.perf_counter
    n_node = len(u)
    while t < t_end - 1e-30:
        t0 = tp()
        n_steps += 1
        if n_steps > st.max_steps:
            raise SolverError(f"slice z={pb.depth*1e6:.0f} um: more than {st.max_steps} steps (t={t*1e9:.3g} ns)")
        du = dt * v
        u_new = u + du
        if pb.outer_bc == "fixed":
            u_new[-1] = 0.0
        t_new = t + dt
        # kinematics at quadrature points
        Frr_o[:] = Frr
        Ftt_o[:] = Ftt
        if k_kin(ops.br0, ops.br1, ops.bt0, ops.bt1, ops.W, u_new, Frr, Ftt) <= 0.0:
            k = int(np.argmin(np.minimum(Frr, Ftt)))
            raise SolverError(f"slice z={pb.depth*1e6:.0f} um: inverted element at R={ops.Rq[k]*1e6:.3g} um, "
                           f"t={t_new*1e9:.4g} ns (dt={dt:.3g} s)")
        F[:, 0, 0] = Frr
        F[:, 1, 1] = Ftt
        t1 = tp()
        timers["other"] += t1 - t0
        if use_visc:
            k_visc(Frr, Ftt, Frr_o, Ftt_o, h_ref, rho0, c_q, dt, cq, cl, div_v, qv)
            sig = mat.update(state, F, dt, q=qv, **band)
        else:
            sig = mat.update(state, F, dt, **band)
        t2 = tp()
        timers["constitutive"] += t2 - t1
        f_int_new = np.empty(n_node)
        k_force(ops.br0, ops.br1, ops.bt0, ops.bt1, np.ascontiguousarray(sig[:, 0, 0]),
                np.ascontiguousarray(sig[:, 1, 1]), qv, Frr, Ftt, f_int_new)
        t3 = tp()
        timers["assembly"] += t3 - t2
        # external force at t_new (dashpot with the half-step velocity: explicit, stable for cfl<=1)
        s.R = R
        f_ext_new, p_w = s.ext_force(piston, t_new, u_new, v)
        a_new = (f_ext_new - f_int_new) / M
        if damping:
            a_new -= damping * v
        if pb.outer_bc == "fixed":
            a_new[-1] = 0.0
        # work increments (trapezoid in the displacement increment)
        W_p += 0.5 * (f_ext[0] + f_ext_new[0]) * du[0]
        W_int += 0.5 * float(np.dot(f_int + f_int_new, du))
        if pb.outer_bc == "dashpot":
            W_out -= 0.5 * (f_ext[-1] + f_ext_new[-1]) * du[-1]
        if damping:
            W_damp += damping * float(np.dot(M * v, du))
        u, f_int, f_ext, a, t = u_new, f_int_new, f_ext_new, a_new, t_new
        # next step size (the wave speed is re-evaluated every step during the shock stage,
        # then every `sound_every` steps with a 5 % margin: it changes slowly afterwards)
        if t < st.t_shock or n_steps % st.sound_every == 0:
            c_q = np.ascontiguousarray(mat.sound_speed(state), dtype=float)
            if t >= st.t_shock:
                c_q = c_q * 1.05
        h_over_sp, thin_ratio = k_dt(h_ref, Frr, c_q, div_v, cq, cl, use_visc, h_target)
        dt_new = st.cfl * h_over_sp * s.dt_scale
        kp = piston.stiffness(R[0] + u[0]) * 2.0 * math.pi * (R[0] + u[0])
        if kp > 0:
            dt_new = min(dt_new, st.cfl * 2.0 / math.sqrt(kp / M[0]))
        dt_new = min(dt_new, 1.1 * dt, t_end - t if t_end - t > 1e-18 else dt)
        dt_avg = 0.5 * (dt + dt_new)
        v_int = v + 0.5 * dt * a                     # velocity at integer time t (for energies/output)
        v = v + dt_avg * a
        dt = dt_new
        r_w = R[0] + u[0]
        if r_w > s.r_max:
            s.r_max, s.t_rmax = r_w, t
        if r_w < st.min_wall_fraction * r_b:
            s.stop_msg = f"cavity closed (r_wall < {st.min_wall_fraction:g} r_b) at t = {t*1e9:.3g} ns"
            break
        if t >= s.next_hist or t >= t_end - 1e-30:
            s.next_hist += s.dt_hist
            KE = 0.5 * float(np.dot(M, v_int**2))
            IE = float(np.dot(ops.W * rho0, state["e"] - s.e_ref))
            if not math.isfinite(KE + IE + r_w):
                raise SolverError(f"slice z={pb.depth*1e6:.0f} um: non-finite state at t={t*1e9:.4g} ns")
            hist["t"].append(t); hist["r"].append(r_w); hist["v"].append(v_int[0]); hist["p"].append(p_w)
            hist["KE"].append(KE); hist["IE"].append(IE); hist["Wp"].append(W_p); hist["Wout"].append(W_out)
            hist["Wdamp"].append(W_damp); hist["Wint"].append(W_int); hist["remap"].append(s.E_remap)
            hist["rcav"].append(cavity_radius(R + u, Frr * Ftt, np.asarray(state["damage"]) >= 0.5,
                                              piston.A_liq if s.core is not None else 0.0)
                                if "damage" in state else r_w)
            rq = ops.Rq * (1.0 + ops.grad(u)[1])
            mkey = "melted_ever" if "melted_ever" in state else "melted"
            if mkey in state:
                m = np.asarray(state[mkey], dtype=bool)
                if m.any():
                    s.melt_r_max = max(s.melt_r_max, float(rq[m].max()))
            if "damage" in state:
                d = np.asarray(state["damage"]) >= 0.5
                if d.any():
                    s.damage_r_max = max(s.damage_r_max, float(rq[d].max()))
            hist["rdmg"].append(s.damage_r_max)
        if out_times and t >= out_times[0]:
            s.t, s.R, s.u, s.sig = t, R, u, sig
            s.snapshot(v_int)
        # rezone when a current element has thinned below the ratio of its initial size
        # (only thinning by expansion triggers it: the wall must have grown by 1/ratio since the
        # last rezone, so shock compression of the wall elements never does)
        if st.rezone and r_w > s.r_last_rezone / st.rezone_ratio:
            if thin_ratio < st.rezone_ratio:
                s.t, s.R, s.u, s.v, s.sig, s.qv, s.dt = t, R, u, v, sig, qv, dt
                s.rezone(piston, r_w)
                R, u, v, F, sig, qv, f_int = s.R, s.u, s.v, s.F, s.sig, s.qv, s.f_int
                Frr, Ftt, h_ref, h_target, M = s.Frr, s.Ftt, s.h_ref, s.h_target, s.M_dyn
                f_ext, a, c_q, dt = s.f_ext, s.a, s.c_q, s.dt
                band = {"h": h_ref} if band else {}
        timers["other"] += tp() - t3
    s.t, s.dt, s.n_steps, s.R, s.u, s.v = t, dt, n_steps, R, u, v
    s.W_p, s.W_out, s.W_damp, s.W_int = W_p, W_out, W_damp, W_int
    # the rest of the loop state, for a caller that continues the run (the heat-coupled windows)
    s.a, s.f_int, s.f_ext, s.c_q, s.sig, s.qv, s.F, s.Frr, s.Ftt = a, f_int, f_ext, c_q, sig, qv, F, Frr, Ftt


def _march_fused(s: _Run):
    """The fused time loop: ``continuum.solid._slice_kernel.advance`` runs the reference step for
    many steps per call; Python only does the rare things (field output, rezone, errors)."""
    from continuum.solid import _piston_kernel as pk
    from continuum.solid import _slice_kernel as sk
    pb, st, ops, mat, state = s.pb, s.st, s.ops, s.mat, s.state
    tp = _time.perf_counter
    timers = s.timers = {"kernel": 0.0, "driver": 0.0}
    t_start = tp()
    pp = s.piston.as_array()

    def pressure(t, r):
        return pk.piston_pressure(pp, t, r)

    mp = mat.kernel_args()
    cq, cl = st.viscosity
    bc = {"dashpot": sk.BC_DASHPOT, "free": sk.BC_FREE, "fixed": sk.BC_FIXED}[pb.outer_bc]
    sc = np.zeros(sk.N_SC)
    isc = np.zeros(sk.N_ISC, dtype=np.int64)
    # one compiled signature whatever the caller's number types: floats as float64, counts as int64
    f = float
    cfg = sk.Config(cfl=f(st.cfl), cq=f(cq), cl=f(cl), rho0=f(s.rho0), c_out=f(s.c_outer * s.dt_scale), G=f(s.G),
                    damping=f(s.damping), t_shock=f(st.t_shock), t_end=f(s.t_end), dt_hist=f(s.dt_hist),
                    r_close=f(st.min_wall_fraction * s.r_b), rezone_ratio=f(st.rezone_ratio),
                    gap=f(GAP_VOLUME_RATIO), r_last=0.0, t_out=0.0, R0=0.0, Rn=0.0,
                    sound_every=int(st.sound_every), max_steps=int(st.max_steps), bc=int(bc),
                    use_visc=bool(s.use_visc), use_damp=bool(s.damping), rezone=bool(st.rezone),
                    dt_scale=f(s.dt_scale), core=1.0 if s.core is not None else 0.0)
    # the run's accumulators continue across calls (the heat-coupled windows call this repeatedly)
    sc[[sk.S_T, sk.S_DT, sk.S_RMAX, sk.S_TRMAX, sk.S_NEXTH, sk.S_WP, sk.S_WINT, sk.S_WOUT, sk.S_WDAMP,
        sk.S_EREMAP, sk.S_MELT, sk.S_DMG]] = (s.t, s.dt, s.r_max, s.t_rmax, s.next_hist, s.W_p, s.W_int,
                                               s.W_out, s.W_damp, s.E_remap, s.melt_r_max, s.damage_r_max)
    isc[sk.I_NSTEPS] = s.n_steps
    buf = np.empty((st.n_history + 8, len(sk.HIST_KEYS)))
    n_node, n_q = len(s.u), len(ops.W)
    scratch = sk.Scratch(np.zeros(n_q), np.zeros(n_q), np.zeros(n_node), np.zeros(n_node), np.zeros(n_q),
                         np.zeros(n_q))
    v_int = np.zeros(n_node)
    f64 = ("F", "be", "J", "rho", "e_v", "W_s", "e", "p", "eps_p", "damage", "T", "melt_frac")

    def packs():
        """The kernel's packs of the run state (contiguous arrays, updated in place by the kernel;
        a rezone replaces them, so they are rebuilt before every call)."""
        for k in f64 + ("Y", "sigma", "sigma_principal"):
            state[k] = np.ascontiguousarray(state[k], dtype=float)
        for k in ("melted", "melted_ever"):
            state[k] = np.ascontiguousarray(state[k], dtype=bool)
        s.sig = state["sigma"]
        for k in ("u", "v", "a", "f_int", "f_ext", "Frr", "Ftt", "div_v", "qv", "c_q", "h_ref", "h_target"):
            setattr(s, k, np.ascontiguousarray(getattr(s, k), dtype=float))
        c = cfg._replace(R0=float(s.R[0]), Rn=float(s.R[-1]), r_last=float(s.r_last_rezone),
                         t_out=float(s.out_times[0]) if s.out_times else math.inf)
        return (c, sk.Ops(ops.br0, ops.br1, ops.bt0, ops.bt1, ops.W, s.M_dyn, ops.Rq, s.h_ref, s.h_target),
                sk.Nodal(s.u, s.v, s.a, v_int, s.f_int, s.f_ext),
                sk.Points(s.Frr, s.Ftt, s.div_v, s.qv, s.c_q, s.e_ref),
                sk.MaterialState(*(state[k] for k in sk.MaterialState._fields)))

    hist = s.hist
    while True:
        c, kops, nodal, pts, ms = packs()
        isc[sk.I_NHIST] = 0
        t0 = tp()
        flags = sk.advance(sc, isc, c, pp, kops, nodal, pts, scratch, ms, mp, buf)
        timers["kernel"] += tp() - t0
        for j, key in enumerate(sk.HIST_KEYS):
            hist[key].extend(buf[:isc[sk.I_NHIST], j].tolist())
        s.t, s.dt, s.n_steps = float(sc[sk.S_T]), float(sc[sk.S_DT]), int(isc[sk.I_NSTEPS])
        if flags < 0:
            z = f"slice z={pb.depth*1e6:.0f} um"
            if flags == sk.E_MAXSTEPS:
                raise SolverError(f"{z}: more than {st.max_steps} steps (t={s.t*1e9:.3g} ns)")
            if flags == sk.E_INVERTED:
                k = int(np.argmin(np.minimum(s.Frr, s.Ftt)))
                raise SolverError(f"{z}: inverted element at R={ops.Rq[k]*1e6:.3g} um, "
                                  f"t={sc[sk.S_TNEW]*1e9:.4g} ns (dt={s.dt:.3g} s)")
            if flags == sk.E_BADJ:
                mat._check_J(s.Frr * s.Ftt)
            raise SolverError(f"{z}: non-finite state at t={s.t*1e9:.4g} ns")
        if flags & sk.F_CLOSED:
            s.stop_msg = f"cavity closed (r_wall < {st.min_wall_fraction:g} r_b) at t = {s.t*1e9:.3g} ns"
            break
        if flags & sk.F_OUTPUT:
            s.snapshot(v_int)
        if flags & sk.F_REZONE:
            s.E_remap = float(sc[sk.S_EREMAP])
            s.rezone(pressure, s.R[0] + s.u[0])
            sc[sk.S_EREMAP], sc[sk.S_DT] = s.E_remap, s.dt
        if flags & sk.F_END:
            break
    s.piston.sync(pp)
    s.W_p, s.W_int, s.W_out, s.W_damp = (float(sc[k]) for k in (sk.S_WP, sk.S_WINT, sk.S_WOUT, sk.S_WDAMP))
    s.E_remap, s.next_hist = float(sc[sk.S_EREMAP]), float(sc[sk.S_NEXTH])
    s.r_max, s.t_rmax = float(sc[sk.S_RMAX]), float(sc[sk.S_TRMAX])
    s.melt_r_max, s.damage_r_max = float(sc[sk.S_MELT]), float(sc[sk.S_DMG])
    timers["driver"] = tp() - t_start - timers["kernel"]


def _rezone(ops, R, u, v, state, sig, qv, h_init, R0_span, mat):
    r = R + u
    r_w, r_o = r[0], r[-1]
    # current positions following the initial grading law, scaled to the current span
    r_target = r_w + np.concatenate([[0.0], np.cumsum(h_init)]) * (r_o - r_w) / R0_span
    R_new = np.interp(r_target, r, R)
    R_new[0], R_new[-1] = R[0], R[-1]
    u_new = r_target - R_new
    u_new[0], u_new[-1] = u[0], u[-1]
    v_new = np.interp(R_new, R, v)
    remapped = _remap_cell_fields(R, R_new, dict(state))
    sig_new = _remap_cell_fields(R, R_new, {"s": sig, "q": qv})
    state.update(remapped)
    if "be" in state and "e" in state and hasattr(mat, "stored_shear_energy"):
        # the remap averages e and b_e separately, and G|dev ε_e(⟨b_e⟩)|² ≤ ⟨G|dev ε_e|²⟩: keep the
        # conservatively remapped total e and give the stored shear energy that the averaging
        # removes to the EOS part as heat (else it reappears as an energy error at the next step)
        W = mat.stored_shear_energy(state["be"])
        state["W_s"] = W
        state["e_v"] = state["e"] - W / mat.rho0
    ops.move_reference(R_new)
    gr, gt = ops.grad(u_new)
    Frr, Ftt = 1.0 + gr, 1.0 + gt
    F = _diag_F(Frr, Ftt, np.zeros((len(Frr), 3, 3)))
    if "F" in state:
        state["F"] = F.copy()
    if "J" in state:          # keep the model's kinematic state consistent with the new F
        state["J"] = Frr * Ftt
    if "rho" in state:
        state["rho"] = mat.rho0 / (Frr * Ftt)
    J = Frr * Ftt
    s, q = sig_new["s"], sig_new["q"]
    f_int = ops.force(J * (s[:, 0, 0] - q) / Frr, J * (s[:, 1, 1] - q) / Ftt)
    return ops.R.copy(), u_new, v_new, F, s, q, f_int


# A cracked element stretched to more than this multiple of its reference volume is an open crack,
# not solid: LiF melt at Tm is 0.68 ρ0 (lif.toml [thermal] rho_liquid_Tm), so no condensed state
# comes near it, while a spalled wall layer's crack reaches 0.03-0.06 ρ0 within tens of ns (ξ2, 100 µm).
GAP_VOLUME_RATIO = 2.0


def cavity_radius(r_node, J, cracked, A_condensed: float = 0.0) -> float:
    """Void-equivalent cavity radius: the radius of an empty hole with the cavity's open area.

    The innermost node is the wall while the solid holds together. When the cavity's pressure
    drops, a thin layer of the cracked (no-tension) wall can break off at a spall crack and coast
    into the cavity with the inward velocity it had (measured: ξ2 at 50-100 µm, 24-28 m/s, a
    layer 2 elements thick): the innermost node then follows the debris, not the wall. The open
    area of such cracks (cracked elements with J > GAP_VOLUME_RATIO; open area A_e (1 − 1/J_e),
    the part of the element not filled by matter at its reference density) is added to the hole:
    r = sqrt(r_0² + Σ A_e (1 − 1/J_e) / π). Without open cracks r = r_0. The compiled loop
    (continuum.solid._slice_kernel) evaluates the same sum at every history sample; the fused-vs-reference
    tests hold the two equal.
    """
    r = np.asarray(r_node, float)
    J = np.asarray(J, float)
    gap = np.asarray(cracked, bool) & (J > GAP_VOLUME_RATIO)
    area = np.pi * (r[1:] ** 2 - r[:-1] ** 2)
    hole = max(r[0] * r[0] - A_condensed / np.pi, 0.0)
    return float(np.sqrt(hole + np.sum(area[gap] * (1.0 - 1.0 / J[gap])) / np.pi))


def _fields_snapshot(t, R, u, v, ops, sig, state, rho0):
    gr, gt = ops.grad(u)
    Frr, Ftt = 1.0 + gr, 1.0 + gt
    snap = {"t": t, "r_node": R + u, "v_node": v.copy(), "R_node": R.copy(),
            "r_q": ops.Rq * Ftt, "sigma_rr": sig[:, 0, 0].copy(), "sigma_tt": sig[:, 1, 1].copy(),
            "sigma_zz": sig[:, 2, 2].copy(), "pressure": -np.trace(sig, axis1=1, axis2=2) / 3.0,
            "rho": rho0 / (Frr * Ftt)}
    for k in ("eps_p", "damage", "T", "melted", "e"):
        if k in state:
            snap[k] = np.asarray(state[k], dtype=float).copy()
    return snap


def _hot_channel(pb: SliceProblem, n_rings: int):
    """The problem's hot channel: None without one (the top-hat gas piston), False when the profile
    melts nothing completely at this depth (no channel), else the ``HotChannel``."""
    from continuum.solid.hotcore import HotChannel
    from continuum.solid.piston import PistonParams
    if pb.hot_channel is None or not isinstance(pb.piston, PistonParams):
        return None
    if pb.r_1e is not None:
        core = HotChannel.gaussian(pb.hot_channel, pb.xi, pb.r_1e, n_rings)
        return False if core is None else core
    return HotChannel.top_hat(pb.hot_channel, pb.xi, pb.r_wall0, n_rings)


def _no_channel(pb: SliceProblem, t_wall0: float) -> SliceResult:
    """The profile melts nothing completely at this depth: no hot channel, no cavity."""
    z = np.zeros(1)
    info = {"n_steps": 0, "n_rezone": 0, "n_elements": 0, "wall_time_s": _time.perf_counter() - t_wall0,
            "timers_s": {}, "kernel": None, "r_b": 0.0, "xi": pb.xi, "t_end": 0.0,
            "stopped": "no completely molten matter (ξ on the axis below the complete-melting energy)",
            "piston": {"r_liquid_m": 0.0}, "h_wall": None, "r_wall_node_end": 0.0, "slow": None,
            "effects": {}}
    energy = energy_balance(z, z, z, z, z, z, z)
    return SliceResult(t=z, r_wall=z, v_wall=z, p_wall=z, energy=energy, r_final=0.0, r_max=0.0, t_rmax=0.0,
                       damage_radius=0.0, melt_radius=0.0, fields=[], info=info, r_cavity=z, r_damage=z)


def _wall_at_rest(hist, window: float, v_rest: float) -> bool:
    """Has the innermost node moved slower than v_rest over the last ``window`` seconds?"""
    t, v = hist["t"], hist["v"]
    if not t or t[-1] - t[0] < window:
        return False
    k = len(t) - 1
    while k > 0 and t[k] > t[-1] - window:
        if abs(v[k]) >= v_rest:
            return False
        k -= 1
    return True


def _inflow_velocity(s: _Run) -> float:
    r"""The cracked zone's net inflow as a wall velocity: v_in = Σ M_i v_i r_i / (r_w Σ M_i) over the
    nodes inside the damage radius (lumped masses M_i, current radii r_i, wall r_w).

    A cohesionless zone coasting in as a whole (incompressible: v r uniform) gives the wall's own
    velocity; the chatter of the innermost node against the condensed channel, or of any single
    node, carries next to no mass and averages out. The nodal minimum it replaces was set by that
    chatter (measured: ξ1 at 390 µm, n_wall 16, the wall node at ±35 m/s for 300 ns after the
    landing while the zone's net inflow was 0.1-0.2 m/s; n_wall 8 ended the stage at the landing):
    a mesh-level event deciding when the quasi-static stage starts."""
    r = s.R + s.u
    zone = r <= max(s.damage_r_max, r[0])
    M = s.ops.M[zone]
    return float(np.dot(M, s.v[zone] * r[zone]) / (r[0] * M.sum()))


def _march_with_heat(s: _Run):
    r"""The mechanical stage, then heat conduction coupled to the solid until the channel has frozen.

    Up to the start of the pressure drop the slice is purely mechanical. From then on the run
    advances in conduction steps Δt: one backward-Euler enthalpy step (``continuum.solid.thermal``)
    of the column [hot channel | solid cells] in its current geometry — the channel is one
    well-mixed cell lining the wall (its mean-to-surface resistance h/(4k), the quasi-steady
    parabolic profile), the void in its centre — then the solid's points take their new energy at
    fixed deformation (their pressure follows from the EOS), and the solid is advanced over Δt by
    the explicit loop. The channel's condensed volume A_cond = m_c v(e_c) is the piston's stop and
    follows the channel's temperature and phase (``continuum.solid.hotcore``).

    The mechanical stage ends once t_relax has passed after the pressure drop, the wall has landed
    on the channel's condensed matter or come to rest (``SlowSettings.v_rest`` over ``rest_window``),
    and the cracked zone as a whole is no longer coming in (its net inflow ``_inflow_velocity`` slower
    than ``v_rest``: a recollapsing cracked zone may still be coasting behind a landed layer). From then on the solid is advanced quasi-statically: its inertia is scaled by
    ``mass_scale`` (the step and the dashpot impedance grow by the square root) and a
    mass-proportional damping of relaxation time ``damping_time`` takes out what is left of the
    motion (dynamic relaxation). The run ends when the channel and the solid have frozen, or
    ``SlowStage.t_max`` later.

    The condensed channel carries tension up to its cavitation strength (``SlowStage.tensile_strength``
    at its temperature) and then cavitates; a void that exists when the pressure drops counts as
    cavitation. Where the channel starts to freeze without ever having cavitated, the paper's Fig. 5B
    mechanism applies (cavitation stops at the crystallisation front: the shrinkage is fed along
    the channel by the melt above) and its volume is held — no void forms at that depth.
    """
    from mpi4py import MPI
    from continuum.solid.thermal import RadialHeat, conductivity
    pb, core, piston, mat, ops = s.pb, s.core, s.piston, s.mat, s.ops
    slow, num = pb.slow, s.st.slow
    march = _march_fused if s.kernel == "fused" else _march_reference
    th = core.thermo
    t_mech = s.t_end
    # heat flows from the start: the channel's condensed matter lines the wall (in the first
    # nanoseconds the conduction length is a few tens of nm: hardly any heat moves, but a channel
    # whose wall is held out for long freezes before it returns)
    t_heat0 = 0.0
    s.hist["Q"] = [0.0] * len(s.hist["t"])
    tp = _time.perf_counter
    t_begin = tp()
    wall_mech = None
    timers = {"mechanics": 0.0, "conduction": 0.0}

    def run_mech(t_to):
        s.t_end = t_to
        t0 = tp()
        march(s)
        timers["mechanics"] += tp() - t0
        s.hist["Q"].extend([s.Q_heat] * (len(s.hist["t"]) - len(s.hist["Q"])))

    run_mech(t_heat0)
    if s.stop_msg:
        s.timers = timers
        return
    e_c = core.ring_e.copy()                       # the channel's rings, innermost first
    nc = len(e_c)
    m_c = core.ring_mass

    def e_mean(e):
        return float(np.dot(m_c, e) / core.mass)

    m_cells = s.rho0 * ops.W
    fed = False
    fed_areas = None

    def nodes():
        """[void edge, ring edges ..., the wall = solid nodes ...]: the rings line the wall in their
        order, each as thick as its condensed area; compressed (the rings fill more than the cavity)
        they share the cavity in proportion."""
        r = s.R + s.u
        A = core.ring_areas(e_c) if fed_areas is None else fed_areas
        A = A * min(1.0, math.pi * r[0] * r[0] / float(A.sum()))
        r2 = r[0] * r[0] - np.cumsum(A[::-1]) / math.pi          # inner edges, from the wall inward
        edges = np.sqrt(np.maximum(r2[::-1], 0.0))
        edges = np.minimum(edges, (1.0 - 1e-6) * r[0])
        inner = np.concatenate((edges, [r[0]]))
        for k in range(nc - 1, -1, -1):   # keep the mesh ordered where round-off would not
            if inner[k] >= inner[k + 1]:
                inner[k] = inner[k + 1] * (1.0 - 1e-6)
        return np.concatenate((inner[:-1], r))

    heat = RadialHeat(MPI.COMM_SELF, nodes(), np.concatenate((m_c, m_cells)))
    n_s = len(m_cells)
    T_boil = np.concatenate((np.full(nc, th.T_boil), np.full(n_s, np.inf)))
    L_vap = np.concatenate((np.full(nc, th.L_vap), np.zeros(n_s)))
    dt = num.dt0
    t = s.t
    t_stop = math.inf
    mass_scaled = False
    r_mech = T_mech = None
    t_frozen = None
    n_th = 0
    while t < t_stop - 1e-18:
        # the mechanical stage is over (after t_relax) once the recollapsing wall has landed on the
        # channel's condensed matter, or has come to rest, and nothing behind it is still coming in:
        # a cracked zone behind a landed spall layer can still be coasting inward (measured: ξ2 at
        # 390 µm, n_wall 32, the layer lands at 46 ns with the zone behind it at 10-17 m/s); the zone's
        # net inflow, not its fastest node (the wall node chatters on the channel: _inflow_velocity). What
        # motion outward is left is the cracked zone's ringing and drift, which a granular medium
        # damps and the cohesionless continuum does not
        coming_in = _inflow_velocity(s) <= -num.v_rest
        settled = t >= t_mech - 1e-18 and (
            (not coming_in and (piston.landed or _wall_at_rest(s.hist, num.rest_window, num.v_rest)))
            or t >= t_mech + num.t_settle_max)
        if not mass_scaled and settled:
            # end of the mechanical stage: record it, then quasi-static dynamics
            r_mech, T_mech, t_mech_end = float(s.R[0] + s.u[0]), float(th.temperature(e_mean(e_c))), t
            wall_mech = tp() - t_begin
            ms = float(num.mass_scale)
            s.v = s.v / math.sqrt(ms)             # keeps the kinetic energy
            s.M_dyn = ops.M * ms
            s.dt_scale = math.sqrt(ms)
            s.a = (s.f_ext - s.f_int) / s.M_dyn
            # dynamic relaxation: damp what is left of the motion (a cohesionless cracked zone
            # would otherwise coast on its leftover momentum for microseconds)
            s.damping = 1.0 / num.damping_time
            piston.crush = False          # quasi-static from here: the condensed matter is elastic
            # the condensed matter goes into tension as it shrinks from here on, until it cavitates
            # (the void opens in the centre, at the hottest, innermost ring); it has already pulled
            # apart if it does not fill the cavity now
            piston.tension = slow.strength_at(float(th.temperature(e_c[0])))
            piston.cavitated = bool(piston.A_liq < math.pi * r_mech * r_mech)
            s.dt_hist = slow.t_max / num.n_history
            s.next_hist = t + s.dt_hist
            mass_scaled = True
            t_stop = t + slow.t_max
        dt = min(dt, t_stop - t)
        if not mass_scaled:   # real dynamics: short windows, one of them ending at t_mech
            dt = min(dt, num.dt_mech, (t_mech - t) if t < t_mech - 1e-18 else math.inf)
        st_ = s.state
        m_cells = s.rho0 * ops.W                   # a rezone redistributes the solid's mass
        heat.set_geometry(nodes(), np.concatenate((m_c, m_cells)))
        Ts, es, Tm = mat.heat_coefficients(st_["rho"], st_["e_v"], st_["damage"])
        heat.set_thermo(np.concatenate((np.full(nc, th.Ts_ref), Ts)), np.concatenate((np.full(nc, th.es_ref), es)),
                        np.concatenate((np.full(nc, th.Tm), Tm)), th.cv, th.L, melting=mat.effects["melting"],
                        T_boil=T_boil, L_vap=L_vap)
        e_old = np.concatenate((e_c, np.asarray(st_["e_v"], float)))
        T_old = heat.temperature(e_old)
        heat.set_conductivity(conductivity(T_old, heat.melt_fraction(e_old), slow.k_solid_300, slow.k_liquid))
        t2 = tp()
        for _ in range(8):     # Newton can stall on the latent plateaus' kinks: a shorter step helps
            try:
                e_new = heat.step(e_old, dt)
                break
            except RuntimeError:
                dt *= 0.25
        else:
            raise SolverError(f"slice z={pb.depth*1e6:.0f} um: heat conduction did not converge at "
                              f"t = {s.t*1e9:.4g} ns (step down to {dt:.3g} s)")
        timers["conduction"] += tp() - t2
        n_th += 1
        dT = float(np.max(np.abs(heat.temperature(e_new) - T_old)))
        # the solid's points take their new energy at fixed deformation
        s.Q_heat += float(np.dot(m_cells, e_new[nc:] - e_old[nc:]))
        dp = mat.set_energy(st_, e_new[nc:])
        if s.kernel == "fused":
            s.sig = st_["sigma"]
        else:
            for a_ in range(3):
                s.sig[:, a_, a_] -= dp
        J = s.Frr * s.Ftt
        s.f_int = ops.force(J * (s.sig[:, 0, 0] - s.qv) / s.Frr, J * (s.sig[:, 1, 1] - s.qv) / s.Ftt)
        s.a = (s.f_ext - s.f_int) / s.M_dyn
        # the channel: its condensed volume is the stop (held once fed by the melt above: the
        # column as a whole has reached its freezing point before it ever cavitated)
        e_c = e_new[:nc].copy()
        if not fed:
            if mass_scaled and not piston.cavitated and th.melt_fraction(e_mean(e_c)) < 1.0:
                fed = True
                fed_areas = core.ring_areas(e_c)
            else:
                piston.A_liq = core.condensed_area(e_c)
                piston.r_liq = math.sqrt(piston.A_liq / math.pi)
                if mass_scaled:
                    piston.tension = slow.strength_at(float(th.temperature(e_c[0])))
        run_mech(t + dt)
        if s.stop_msg:
            break
        t = s.t
        frozen = not np.any(th.melt_fraction(e_c) > 0.0) and not np.any(np.asarray(s.state["melt_frac"]) > 0.0) \
            and not np.any(np.asarray(s.state["melted"]))
        if mass_scaled and frozen:
            t_frozen = t
            break
        grow = 1.5 if dT < 0.5 * num.dT_step else (1.0 if dT < num.dT_step else 0.5)
        dt = min(dt * grow, num.dt_max)
    if r_mech is None:
        r_mech, T_mech, t_mech_end = float(s.R[0] + s.u[0]), float(th.temperature(e_mean(e_c))), s.t
    s.slow_info = {"r_mech": r_mech, "t_mech": t_mech_end, "T_channel_mech_K": T_mech, "t_frozen": t_frozen,
                   "t_end": s.t, "n_conduction_steps": n_th,
                   "newton_per_step": heat.n_newton / max(heat.n_steps, 1), "fed": fed,
                   "cavitated": bool(piston.cavitated), "T_channel_end_K": float(th.temperature(e_mean(e_c))),
                   "melt_fraction_channel_end": float(np.dot(m_c, th.melt_fraction(e_c)) / core.mass),
                   "A_condensed_end_m2": float(piston.A_liq), "heat_into_solid_J_m": s.Q_heat,
                   "channel_heat_J_m": core.E_heat, "mass_scale": float(num.mass_scale),
                   "T_max_end_K": float(np.max(s.state["T"])),
                   # wall time of the two stages (the mechanical one from the start of this march)
                   "wall_mech_s": tp() - t_begin if wall_mech is None else wall_mech,
                   "wall_slow_s": 0.0 if wall_mech is None else tp() - t_begin - wall_mech}
    s.timers = timers
