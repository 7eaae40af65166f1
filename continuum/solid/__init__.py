"""Continuum solid models of the cold crystal (DOLFINx, finite strain): what the geometries share,
and one module per geometry.

Shared:

* :mod:`continuum.solid.problem` — the problem set-up from explicit numbers (``SolidProblem``,
  ``SliceProblem``), the solver settings (``SolverSettings``), the material factory
  (``solid_material``: material data + effects -> ``continuum.material.MaterialModel``);
* :mod:`continuum.solid.piston` — the cavity-pressure laws (gas piston ``PistonParams`` /
  ``GasPiston``, ``PrescribedPressure``) and :mod:`continuum.solid._piston_kernel`, the compiled
  twin of the gas piston;
* :mod:`continuum.solid.viscosity` — the artificial (shock) viscosity;
* :mod:`continuum.solid.energy` — the energy balance of a run.

Geometries:

* :mod:`continuum.solid.slice` (+ ``_slice_kernel``) — the depth slice, 1D radial (cylindrical,
  plane strain in z);
* :mod:`continuum.solid.channel` (+ ``channel_kernel``, ``channel_gas``) — the (r, z) channel
  (DESIGN §2): the meridian plane with the free surface, on the same settings, material, piston
  law and energy balance (its problem ``ChannelProblem`` lives in its module; docs/CHANNEL.md).

The constitutive model itself (EOS, strength, melting, damage) serves every continuum model,
the Baer–Nunziato crater module included, and stays in :mod:`continuum.material`.
"""
