"""dnsdem — a lean DNS-DEM: pseudospectral forced isotropic turbulence with four-way-coupled
adhesive DEM particles, in the seed paper's nondimensional units. Produces smolagg's reference
data.

Fluid API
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

import os as _os

# libgomp (numba's "omp" threading layer) lets idle workers spin for ~300 000 iterations after
# each parallel loop; on 2 cores they then steal the CPU from the FFTW threads that run next.
# 10 000 spins cut the 2-thread 128³ fluid step by ~15 % (bench_dnsdem_fluid) and left the DEM
# loops as fast as before (bench_dem_rigid); it must be set before libgomp is loaded, and a
# value that the user has set wins.
_os.environ.setdefault("GOMP_SPINCOUNT", "10000")

__version__ = "0.1.0"
