"""The slave of the hysteretic spring element's FMI 2.0 co-simulation FMU (:mod:`leafspring.vehicle.element.fmu`).

This file is the template :func:`leafspring.vehicle.element.fmu.export_fmu` copies into the FMU with the element's
values in place of ``ELEMENT = None``; it runs inside the host's embedded Python through ``pythonfmu`` and needs
nothing but the standard library and ``pythonfmu`` (no numba, no numpy, no leafspring), so that a host only has
to provide a Python with ``pythonfmu``.

The element (:mod:`leafspring.vehicle.element`), per spring about its preload:

    F(q, q') = k_inf q + sum_j k_j (q - s_j) + c_s q' + offset,   |k_j (q - s_j)| <= k_j d_j lambda(q),

lambda(q) = max(0, 1 + gl q), gl = load_direction g k_inf / P, with the arithmetic of the numba kernel
:func:`leafspring.vehicle.element._kernels.element_history` in the same order (plain Python floats are the same
IEEE doubles), so the FMU and the kernel agree to round-off on the same deflection history.

Co-simulation semantics: the sliders are committed at the deflection of the last communication point. Inputs
set at a communication point are taken along the straight path from the committed deflection (the deflection
linearly interpolated over the communication step), in sub-steps of at most ``max_substep`` [m] (the return map
is rate-independent, so the path and not its timing matters; sub-steps resolve the slip limits' load factor
along it). The force output depends directly on the inputs (trial return map along that path, not committed),
and ``doStep`` commits it; between communication points the inputs are held. A non-finite input makes
``doStep`` refuse the step with fmi2Discard and an error message (the force reads NaN meanwhile; the state
is kept, a finite input goes on from it).
"""
import math

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Boolean, Integer, Real
from pythonfmu.enums import Fmi2Status

ELEMENT = None   # replaced by the element's values when the FMU is built

MAX_SUBSTEPS = 100000   # per communication step: bounds doStep on an absurd input (sub-steps then grow)


class _Real(Real):
    """A Real with its unit in modelDescription.xml (pythonfmu writes none)."""

    def __init__(self, name, unit, **kwargs):
        super().__init__(name, **kwargs)
        self.unit = unit

    def to_xml(self):
        node = super().to_xml()
        node.find("Real").set("unit", self.unit)
        return node


class LeafspringElement(Fmi2Slave):
    """One leaf spring about its preload: leafspring's hysteretic (Iwan) spring element."""

    author = "leafspring"
    description = ("leafspring hysteretic spring element (Iwan model) of one leaf spring about its preload: "
                   "input its deflection and rate, output its force")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        el = ELEMENT
        n = len(el["slider_stiffness"])
        self.deflection = 0.0
        self.deflection_rate = 0.0
        self.elastic_stiffness = float(el["elastic_stiffness"])
        self.damping = float(el["damping"])
        self.slip_load_gain = float(el["slip_load_gain"])
        self.preload = float(el["preload"])
        self.k = [float(v) for v in el["slider_stiffness"]]
        self.d = [float(v) for v in el["slip_displacement"]]
        self.load_direction = 1
        self.start_preloaded = True
        self.max_substep = float(el["max_substep"])
        self._reset_state()

        par, fixed = Fmi2Causality.parameter, Fmi2Variability.fixed
        self.register_variable(_Real(
            "deflection", "m", causality=Fmi2Causality.input, variability=Fmi2Variability.continuous,
            description="deflection of the spring about its preload, positive in the sense of load_direction"))
        self.register_variable(_Real(
            "deflection_rate", "m/s", causality=Fmi2Causality.input, variability=Fmi2Variability.continuous,
            description="rate of the deflection (drives the structural damping c_s only)"))
        self.register_variable(_Real(
            "force", "N", causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
            getter=self._force, description="force of the spring about its preload, same sense as the deflection"))
        self.register_variable(_Real(
            "slider_work", "J", causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
            getter=self._work, description="work dissipated in the sliders since the start (c_s excluded)"))
        self.register_variable(_Real("elastic_stiffness", "N/m", causality=par, variability=fixed,
                                     description="k_inf, the spring in parallel with the sliders"))
        self.register_variable(_Real("damping", "N.s/m", causality=par, variability=fixed,
                                     description="c_s, the structural damping"))
        self.register_variable(_Real("slip_load_gain", "1", causality=par, variability=fixed,
                                     description="g: slip limits x max(0, 1 + g k_inf q / preload), q compression "
                                                 "positive"))
        self.register_variable(_Real("preload", "N", causality=par, variability=fixed,
                                     description="static load of the spring (scales the load gain)"))
        for j in range(n):
            self.register_variable(_Real(
                f"slider_stiffness[{j + 1}]", "N/m", causality=par, variability=fixed,
                getter=lambda j=j: self.k[j], setter=lambda v, j=j: self.k.__setitem__(j, float(v)),
                description=f"k_{j + 1}, stiffness of Jenkins element {j + 1}"))
        for j in range(n):
            self.register_variable(_Real(
                f"slip_displacement[{j + 1}]", "m", causality=par, variability=fixed,
                getter=lambda j=j: self.d[j], setter=lambda v, j=j: self.d.__setitem__(j, float(v)),
                description=f"d_{j + 1}, slip displacement of Jenkins element {j + 1} (slip force k_{j + 1} "
                            f"d_{j + 1} at the preload)"))
        self.register_variable(Integer(
            "load_direction", causality=par, variability=fixed,
            description="sense of a positive deflection: +1 compression (the rig's and element.toml's), -1 "
                        "extension (leafspring ride's)"))
        self.register_variable(Boolean(
            "start_preloaded", causality=par, variability=fixed,
            description="true: start in the state the preload leaves (every slider at its slip limit, loading "
                        "slips at once); false: virgin (all sliders unstressed)"))
        self.register_variable(_Real("max_substep", "m", causality=par, variability=fixed,
                                     description="largest deflection increment of one sub-step of doStep"))

    # -- state ------------------------------------------------------------------------------
    def _reset_state(self):
        """The committed state at deflection 0 from the parameters (preloaded or virgin)."""
        sgn = 1.0 if self.load_direction >= 0 else -1.0
        if self.start_preloaded:
            self.s = [-sgn * dj for dj in self.d]
            self.offset = -sgn * sum(kj * dj for kj, dj in zip(self.k, self.d))
        else:
            self.s = [0.0] * len(self.d)
            self.offset = 0.0
        self.gl = 0.0 if self.slip_load_gain == 0 else sgn * self.slip_load_gain * self.elastic_stiffness / self.preload
        self.q_c = 0.0          # committed deflection
        self.w_c = 0.0          # committed slider work
        self._trial = None      # (q, s, w, slider force) of the trial path to the current input

    def _check_parameters(self):
        bad = []
        if not (math.isfinite(self.elastic_stiffness) and self.elastic_stiffness >= 0):
            bad.append("elastic_stiffness must be >= 0")
        if not (math.isfinite(self.damping) and self.damping >= 0):
            bad.append("damping must be >= 0")
        if not (math.isfinite(self.slip_load_gain) and self.slip_load_gain >= 0):
            bad.append("slip_load_gain must be >= 0")
        if self.slip_load_gain > 0 and not (math.isfinite(self.preload) and self.preload > 0):
            bad.append("preload must be > 0 with a load gain")
        if not all(math.isfinite(v) and v >= 0 for v in self.k):
            bad.append("slider_stiffness must be >= 0")
        if not all(math.isfinite(v) and v > 0 for v in self.d):
            bad.append("slip_displacement must be > 0")
        if self.load_direction not in (1, -1):
            bad.append(f"load_direction = {self.load_direction}: give +1 (compression) or -1 (extension)")
        if not (math.isfinite(self.max_substep) and self.max_substep > 0):
            bad.append("max_substep must be > 0")
        return bad

    def exit_initialization_mode(self):
        bad = self._check_parameters()
        if bad:
            msg = "invalid parameters: " + "; ".join(bad)
            self.log(msg, Fmi2Status.error)
            raise ValueError(msg)
        self._reset_state()

    def _path(self, q):
        """(slider positions, slider work, slider extensions e_j = q - s_j) after the straight path from the
        committed deflection
        to q in sub-steps of at most max_substep, the arithmetic of element_history at each sub-step."""
        q0 = self.q_c
        n = max(1, min(MAX_SUBSTEPS, int(math.ceil(abs(q - q0) / self.max_substep))))
        s = list(self.s)
        w = self.w_c
        k, d, gl = self.k, self.d, self.gl
        ext = [0.0] * len(k)
        for m in range(1, n + 1):
            qm = q if m == n else q0 + (q - q0) * (m / n)
            lam = 1.0 + gl * qm
            if lam < 0.0:
                lam = 0.0
            for j in range(len(k)):
                e = qm - s[j]
                dj = d[j] * lam
                if e > dj:
                    w += k[j] * dj * (e - dj)
                    e = dj
                elif e < -dj:
                    w += k[j] * dj * (-dj - e)
                    e = -dj
                s[j] = qm - e
                ext[j] = e
        return s, w, ext

    def _trial_path(self):
        q = float(self.deflection)
        if self._trial is None or self._trial[0] != q:
            self._trial = (q, *self._path(q))
        return self._trial

    def _inputs_finite(self):
        return math.isfinite(self.deflection) and math.isfinite(self.deflection_rate)

    def _force(self):
        if not self._inputs_finite():
            return math.nan
        q, s, w, ext = self._trial_path()
        # element_history's order: k_inf q + c q' + offset, then the sliders one by one
        f = self.elastic_stiffness * q + self.damping * float(self.deflection_rate) + self.offset
        for j in range(len(self.k)):
            f += self.k[j] * ext[j]
        return f

    def _work(self):
        if not math.isfinite(self.deflection):
            return math.nan
        return self._trial_path()[2]

    def do_step(self, current_time, step_size):
        if not self._inputs_finite():
            # pythonfmu's wrapper returns fmi2Discard for False (an exception would be fmi2Fatal, the instance
            # lost): the step is refused, the state kept, the host may go on with a finite input
            self.log(f"t = {current_time!r} s: input deflection = {self.deflection!r} m, deflection_rate = "
                     f"{self.deflection_rate!r} m/s is not finite; step refused, the spring's state is kept at "
                     f"the last finite input", Fmi2Status.error)
            return False
        q, s, w, _ = self._trial_path()
        self.s, self.w_c, self.q_c = list(s), w, q
        return True
