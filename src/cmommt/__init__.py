"""cmommt: cooperative multi-robot observation of multiple moving targets.

The package is organised as the system is:

* :mod:`cmommt.sim` -- scenario simulation, local views, the A-metric, trajectory files;
* :mod:`cmommt.mld` -- mixed logical dynamical (MLD) systems, CFTOC-to-MILP transcription
  and the CMOMMT MLD model of the seed paper, eqs. (2)-(18);
* :mod:`cmommt.solvers` -- MILP solver backends behind one interface (HiGHS by default);
* :mod:`cmommt.controllers` -- controllers (A-CMOMMT, baselines, MPC) behind one registry;
* :mod:`cmommt.experiments` -- the seed's experiments as resumable sweeps;
* :mod:`cmommt.viz` -- figures, animations and the replay page of runs;
* :mod:`cmommt.rl` -- the scenario as a PettingZoo environment;
* :mod:`cmommt.cli` -- the ``cmommt`` command line.
"""

from cmommt._version import __version__

__all__ = ["__version__"]
