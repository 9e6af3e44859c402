"""The compiled kernel's arguments, bundled by what they describe (Numba-compatible named tuples).

:func:`armtune.sim.engine.kernel_bundles` builds all six from a validated request in one place;
:func:`armtune.sim.kernel.template.run_range` reads them by name. Shapes (B candidates, T samples, n joints;
a leading dimension of 1 broadcasts over the batch):

* :class:`ReferenceData`: the motion ``qr, qdr, qddr`` (T, n), the nominal inertia ``M0d``
  (T, n, n), bias ``h0d`` and model torque ``tau_ideal`` (T, n) on it, the control period ``dt`` [s].
* :class:`PlantData`: structure ``S``, inertials ``P`` (Bp, n, 10), armature ``arm`` (Bp, n),
  friction ``visc, coul`` (Bf, n) and its speed scale ``vs`` [rad/s], the integrator code and
  ``substeps``, initial state ``q0, qd0`` (Bq, n), limits ``lower, upper`` (n,) with ``margin`` [rad]
  and the tracking ``err_bound`` [rad] beyond which a candidate is stopped.
* :class:`ControlData`: ``law, mode, fuzzy`` codes, parameter rows ``cpar`` (B, 4n + 2), the fuzzy
  sets ``centers, sigma`` (m,) and ``rules`` (Br, 2, m, m), feed-forward ``ff`` (Bff, T or 0, n),
  nominal model ``Pn`` (n, 10), ``armn`` (n,), effort limit ``effort`` (n,) [N m].
* :class:`SensingData`: the realistic loop (:class:`armtune.sim.sensing.Sensing`): ``difference``,
  filter ``order`` (0: none), per candidate the filter coefficient ``a`` (Bs,), ``delay`` (Bs,)
  int [samples], ``lag`` (Bs,) bool on/off with coefficient ``b`` (Bs,); ``rate_limit`` [N m/s]
  (inf: none).
* :class:`DisturbanceData`: flange wrench ``W`` (Bw, T, 6), sensor noise ``nq, nqd`` (Bn, T, n),
  quanta ``quant_q, quant_qd`` (n,).
* :class:`Outputs`: ``status, fail_step`` (B,), ``metrics`` (B, N_METRICS, n), ``sat_steps``
  (B, n), ``record``, and when recording ``Q, QD, TAU, TAUD`` (B, T, n) and ``AUX`` (B, T, 4n).
"""

from __future__ import annotations

from collections import namedtuple

ReferenceData = namedtuple("ReferenceData", "qr qdr qddr M0d h0d tau_ideal dt")
PlantData = namedtuple(
    "PlantData", "S P arm visc coul vs integrator substeps q0 qd0 lower upper margin err_bound"
)
ControlData = namedtuple("ControlData", "law mode fuzzy cpar centers sigma rules ff Pn armn effort")
SensingData = namedtuple("SensingData", "difference order a delay lag b rate_limit")
DisturbanceData = namedtuple("DisturbanceData", "W nq nqd quant_q quant_qd")
Outputs = namedtuple("Outputs", "status fail_step metrics sat_steps record Q QD TAU TAUD AUX")
