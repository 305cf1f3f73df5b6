"""SSP 1.0 (System Structure and Parameterization) archives: write a scenario as one, read one
back as a scenario.

An ``.ssp`` file is a zip with ``SystemStructure.ssd`` (components, connectors, connections,
parameter values) and the FMUs under ``resources/``.  SSP describes the structure, not the
master: the step sizes go into the Open Simulation Platform's annotation, which libcosim reads
(``osp:FixedStepAlgorithm baseStepSize`` on ``ssd:DefaultExperiment``, ``osp:StepSizeHint`` per
component; element names as libcosim's ``src/cosim/ssp/ssp_parser.cpp`` reads them, with the
literal prefixes ``ssd:``, ``ssc:``, ``ssv:``, ``osp:``), and everything else a scenario says
(exact rates, continuous instances, phases, delays, jitter, stop conditions, record lists,
seed, algorithm) into an annotation of the orchestrator's own, ``type="org.fmi-orchestrator.scenario"``
(archives with an earlier name, ``ssp_format.LEGACY_ANNOTATIONS``, are still read),
which carries the resolved scenario as JSON.

Reading (``read_ssp``) checks the archive completely before anything is instantiated (every
problem names the SSD element) and returns a scenario dict for ``load_scenario``; the FMUs are
unzipped into a temporary folder of the process (one per archive content, removed at exit).  With that annotation the
scenario is the exported one (the SSD is still authoritative for components, FMUs, connections
and parameter values); without it, every component is a discrete instance at its step size
hint (else the base step size) and the algorithm is Jacobi (what a fixed-step master such as
libcosim does: every instance reads the values of the previous step).
"""
from __future__ import annotations

from .ssp_format import LEGACY_ANNOTATIONS, NS, OSP_ANNOTATION, OWN_ANNOTATION, SspWarning
from .ssp_read import read_ssp
from .ssp_write import base_step, build_ssd, inexpressible, write_ssp

__all__ = ["LEGACY_ANNOTATIONS", "NS", "OSP_ANNOTATION", "OWN_ANNOTATION", "SspWarning", "base_step",
           "build_ssd", "inexpressible", "read_ssp", "write_ssp"]
