"""dnsdem — a lean DNS-DEM: pseudospectral forced isotropic turbulence with four-way-coupled
adhesive DEM particles, in the seed paper's nondimensional units. Produces smolagg's reference
data.

Fluid API (issue 5)
-------------------
``dnsdem.fft.make_plan(N, threads, backend)``
    FFT plan and field layout (:class:`dnsdem.fft.SpectralPlan`; pyfftw, scipy, numpy).
``dnsdem.navier_stokes.FluidConfig``, ``dnsdem.forcing.LundgrenForcing``
    Case parameters (defaults: 128³, ν = 0.001, Δt = 0.005, band |k| < 3.5, q0 = 0.113).
``dnsdem.timestepping.FluidSolver(config, threads=…)``
    ``step(f_P=None)``, or ``begin_step()`` → physical (u, ω) then ``finish_step(f_P)``.
``dnsdem.spinup.stationary_field(config, compute=False)``
    The cached spun-up field (:class:`dnsdem.spinup.StationaryField`; ``.solver()``).
``python -m dnsdem spinup --N 128`` / ``python -m dnsdem taylor-green …``
    Command line.
"""

__version__ = "0.1.0"
