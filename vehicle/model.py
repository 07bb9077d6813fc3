"""The 6-DOF vertical freight-wagon model (paper Fig. 18, Table 2), built as a bond graph.

Degrees of freedom (paper Fig. 18): body bounce z_w and pitch theta_w, front and rear bogie
bounce z_b1, z_b2 and pitch theta_b1, theta_b2. Sign convention: z up; a point at
longitudinal coordinate s (forward positive, from the body or bogie centre) moves by
z + s*theta. The front pivot is at s = +l_w, the rear at -l_w; the wheelsets of a bogie at
+-l_b from its centre. Axle 1 is the leading axle, axle 4 the trailing one.

Connections
-----------
* **Primary suspension** -- per wheelset the two leaf springs of that axle in parallel:
  stiffness 2*k1 and damping 2*c1 (k1, c1 per spring). In this vertical-plane model the left
  and right springs of an axle see the same deflection, so one deflection (and one tracker,
  see :mod:`leafspring.vehicle.tracker`) per axle serves both springs.
* **Centre pivot** (paper Fig. 19) -- a stiff vertical link between the body point above the
  pivot and the bogie centre, stiffness :data:`PIVOT_STIFFNESS` and damping
  :data:`PIVOT_DAMPING` (overridable), plus the torsional spring k_s and damper c_s of
  Table 2 between body pitch and bogie pitch.
* **Wheelsets** follow the rail: the rail enters as a flow source (the rail's vertical
  velocity under each wheel, with the geometric delays of the axle positions).

Which force of the rig k1, c1 stand for (:data:`SPRING_FORCE_CHANNEL`): the wheelsets are massless and follow
the rail, so whatever moves with an axle (axle box, the spring's clamp and the share of its leaves that follows
the clamp) has its inertia supplied by the rail and none of it reaches the bogie; the bogie (Table 2's mass)
receives the force the spring puts into its frame through the tips. That is the rig's ``supports`` force
(``leafspring.fem.rig.cyclic``), not the actuator's, which also carries the clamp-side inertia (about 49 kg for
the reference spring: -16 % of S at 15 Hz, -4 % at 7.4 Hz, the top of a
ride's deflection band). The tips' own share of the spring's mass
(whole spring less its momentum mass, about 11 kg a spring) moves with the bogie and is left in Table 2's
bogie mass (under 1 % of it with four springs). Surfaces of another channel make the ride warn.

Gravity and equilibrium: gravity enters as effort sources (-m g on each bounce junction).
Ride responses are computed *about the static equilibrium*: gravity is balanced by the
springs' static preload and k1, c1 act on the dynamic deflection about it -- k1 is the
dynamic (secant) stiffness the rig measures about the preload, so a time-varying k1 in the
nonlinear mode does not move the equilibrium. :meth:`WagonModel.static_equilibrium` gives
the static state itself (used in the tests: deflections m g / k).

State vector (from the bond graph, 14 states): momenta of the six inertias, then the
displacements of the eight springs: pivot links 1, 2, torsion springs 1, 2, axle springs
1..4. The axle spring displacement is the spring's dynamic *extension* (bogie point minus
rail; negative = compressed). The 6-DOF positions are not states; the 14 states have two
invariants (the link and torsion displacements over-determine the body position), so A has
two zero eigenvalues besides the 12 of the mechanical modes.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np

from leafspring.constants import GRAVITY  # the project's one standard gravity, 9.80665 m/s^2 (re-exported here)

from .bondgraph import BondGraph

log = logging.getLogger(__name__)

__all__ = ["WagonParams", "WagonModel", "build_bond_graph", "DEFAULT_K1", "DEFAULT_C1", "SPRING_FORCE_CHANNEL",
           "PIVOT_STIFFNESS", "PIVOT_DAMPING", "GRAVITY", "N_AXLES", "STATE_NAMES", "N_STATES", "N_MOMENTA",
           "P_BODY_BOUNCE", "P_BODY_PITCH", "P_BOGIE_BOUNCE", "P_BOGIE_PITCH", "Q_AXLE"]

N_AXLES = 4
SPRING_FORCE_CHANNEL = "supports"  # the rig force channel consistent with the model's masses (module docstring)
# Default primary suspension per spring (used when no surfaces are given):
DEFAULT_K1 = 2.3e6   # N/m, the reference spring's stiffness about its preload (leafspring/data/reference-spring.toml)
DEFAULT_C1 = 1.5e4   # N s/m, loss factor eta = 0.2 at 5 Hz: c = eta*k1/(2*pi*5 Hz) = 1.46e4 (mid of 0.1-0.3)
# Centre pivot vertical link (not in Table 2; the paper treats the pivot as a rigid vertical joint):
PIVOT_STIFFNESS = 1.0e8  # N/m, ~11x the 4*2*k1 of a bogie's springs: link deflection < 10 % of the springs'
PIVOT_DAMPING = 1.0e5    # N s/m, damping ratio ~0.07 of the bogie-on-link mode (~24 Hz), keeps it bounded

STATE_NAMES = ("p_body_bounce", "p_body_pitch", "p_bogie1_bounce", "p_bogie1_pitch", "p_bogie2_bounce",
               "p_bogie2_pitch", "q_pivot1", "q_pivot2", "q_torsion1", "q_torsion2",
               "q_axle1", "q_axle2", "q_axle3", "q_axle4")
# The state layout (module docstring), by name: WagonModel checks it against the bond graph's state order.
N_STATES = len(STATE_NAMES)                                    # 14
N_MOMENTA = 6                                                  # momenta first, then the 8 spring displacements
P_BODY_BOUNCE = STATE_NAMES.index("p_body_bounce")             # 0: body bounce momentum [kg m/s]
P_BODY_PITCH = STATE_NAMES.index("p_body_pitch")               # 1: body pitch angular momentum [kg m^2/s]
P_BOGIE_BOUNCE = tuple(STATE_NAMES.index(f"p_bogie{i}_bounce") for i in (1, 2))   # (2, 4)
P_BOGIE_PITCH = tuple(STATE_NAMES.index(f"p_bogie{i}_pitch") for i in (1, 2))     # (3, 5)
Q_AXLE = tuple(STATE_NAMES.index(f"q_axle{a + 1}") for a in range(N_AXLES))       # (10, 11, 12, 13): extensions [m]


@dataclass(frozen=True)
class WagonParams:
    """Wagon parameters, SI units; defaults are the paper's Table 2 plus stated pivot/spring values.

    Attributes
    ----------
    body_mass : float, [kg]            M_w, body and load (Table 2: 50000)
    bogie_mass : float, [kg]           m_b (4750)
    body_half_pivot_distance : float, [m]   l_w (4.5)
    bogie_half_length : float, [m]     l_b, half the wheelbase (1.7)
    body_inertia : float, [kg m^2]     J_w (986840)
    bogie_inertia : float, [kg m^2]    J_b (1590)
    torsional_stiffness : float, [N m/rad]   k_s (1e7)
    torsional_damping : float, [N m s/rad]   c_s (2000)
    pivot_stiffness, pivot_damping : float, [N/m], [N s/m]  the stiff vertical pivot link
    k1, c1 : float, [N/m], [N s/m]     per leaf spring; an axle carries two in parallel
    """

    body_mass: float = 50000.0
    bogie_mass: float = 4750.0
    body_half_pivot_distance: float = 4.5
    bogie_half_length: float = 1.7
    body_inertia: float = 986840.0
    bogie_inertia: float = 1590.0
    torsional_stiffness: float = 1.0e7
    torsional_damping: float = 2000.0
    pivot_stiffness: float = PIVOT_STIFFNESS
    pivot_damping: float = PIVOT_DAMPING
    k1: float = DEFAULT_K1
    c1: float = DEFAULT_C1

    def __post_init__(self):
        for name, v in self.__dict__.items():
            if not np.isfinite(v) or v < 0 or (v == 0 and name not in ("torsional_damping", "pivot_damping", "c1")):
                raise ValueError(f"WagonParams.{name} = {float(v)!r} must be finite and positive")

    @property
    def axle_positions(self) -> np.ndarray:
        """s of axles 1..4 from the body centre, forward positive, shape (4,), [m]."""
        lw, lb = self.body_half_pivot_distance, self.bogie_half_length
        return np.array([lw + lb, lw - lb, -lw + lb, -lw - lb])

    @property
    def axle_delays(self) -> np.ndarray:
        """Track coordinate of each axle at t = 0 (trailing axle at x = 0), shape (4,), [m]."""
        return self.axle_positions - self.axle_positions[-1]

    @property
    def length(self) -> float:
        """Distance from the leading to the trailing axle [m]."""
        return float(self.axle_delays[0])


def build_bond_graph(p: WagonParams, k1=None, c1=None) -> BondGraph:
    """The wagon's bond graph (cf. paper Fig. 22).

    ``k1``, ``c1`` may be length-4 sequences (per axle, per spring); default ``p.k1``, ``p.c1``.

    Structure: a 1-junction per velocity (body bounce/pitch, bogie bounce/pitch) with its I
    element (and gravity Se on the bounce junctions). Each connection is a 0-junction that
    forms the relative velocity: lever arms enter through TF elements (modulus = the arm s,
    flow s*omega, effort moment = s*force); the relative velocity goes to a 1-junction
    holding the connection's C (stiffness) and R (damping). Rail velocities are Sf sources
    on the axle 0-junctions.
    """
    k1 = np.broadcast_to(np.asarray(p.k1 if k1 is None else k1, dtype=float), (N_AXLES,))
    c1 = np.broadcast_to(np.asarray(p.c1 if c1 is None else c1, dtype=float), (N_AXLES,))
    g = BondGraph()
    lw = p.body_half_pivot_distance
    # inertias first (state order), then compliances
    g.add("I", "I_body_bounce", p.body_mass)
    g.add("I", "I_body_pitch", p.body_inertia)
    for i in (1, 2):
        g.add("I", f"I_bogie{i}_bounce", p.bogie_mass)
        g.add("I", f"I_bogie{i}_pitch", p.bogie_inertia)
    for i in (1, 2):
        g.add("C", f"C_pivot{i}", p.pivot_stiffness)
    for i in (1, 2):
        g.add("C", f"C_torsion{i}", p.torsional_stiffness)
    for j in range(N_AXLES):
        g.add("C", f"C_axle{j + 1}", 2.0 * k1[j])

    g.add("1", "1_body_v")
    g.add("1", "1_body_w")
    g.bond("1_body_v", "I_body_bounce")
    g.bond("1_body_w", "I_body_pitch")
    g.add("Se", "Se_body_g", -p.body_mass, input="g")
    g.bond("Se_body_g", "1_body_v")
    for i, s in ((1, lw), (2, -lw)):
        v, w = f"1_bogie{i}_v", f"1_bogie{i}_w"
        g.add("1", v)
        g.add("1", w)
        g.bond(v, f"I_bogie{i}_bounce")
        g.bond(w, f"I_bogie{i}_pitch")
        g.add("Se", f"Se_bogie{i}_g", -p.bogie_mass, input="g")
        g.bond(f"Se_bogie{i}_g", v)
        # pivot link: v_rel = v_body + s*w_body - v_bogie
        j0, j1 = f"0_pivot{i}", f"1_pivot{i}"
        g.add("0", j0)
        g.add("1", j1)
        g.add("TF", f"TF_pivot{i}", s)
        g.bond("1_body_v", j0)
        g.bond("1_body_w", f"TF_pivot{i}")
        g.bond(f"TF_pivot{i}", j0)
        g.bond(j0, v)
        g.bond(j0, j1)
        g.bond(j1, f"C_pivot{i}")
        g.add("R", f"R_pivot{i}", p.pivot_damping)
        g.bond(j1, f"R_pivot{i}")
        # torsion spring and damper: w_rel = w_body - w_bogie
        t0, t1 = f"0_torsion{i}", f"1_torsion{i}"
        g.add("0", t0)
        g.add("1", t1)
        g.bond("1_body_w", t0)
        g.bond(t0, w)
        g.bond(t0, t1)
        g.bond(t1, f"C_torsion{i}")
        g.add("R", f"R_torsion{i}", p.torsional_damping)
        g.bond(t1, f"R_torsion{i}")
    for j, s_axle in enumerate(p.axle_positions):
        i = 1 if j < 2 else 2
        arm = s_axle - (lw if i == 1 else -lw)
        a0, a1 = f"0_axle{j + 1}", f"1_axle{j + 1}"
        g.add("0", a0)
        g.add("1", a1)
        g.add("TF", f"TF_axle{j + 1}", arm)
        g.add("Sf", f"Sf_rail{j + 1}", 1.0, input=f"rail_velocity{j + 1}")
        g.bond(f"1_bogie{i}_v", a0)
        g.bond(f"1_bogie{i}_w", f"TF_axle{j + 1}")
        g.bond(f"TF_axle{j + 1}", a0)
        g.bond(a0, f"Sf_rail{j + 1}")      # v_rel = v_bogie + arm*w_bogie - v_rail
        g.bond(a0, a1)
        g.bond(a1, f"C_axle{j + 1}")
        g.add("R", f"R_axle{j + 1}", 2.0 * c1[j])
        g.bond(a1, f"R_axle{j + 1}")
    return g


@dataclass(frozen=True, eq=False)
class WagonModel:
    """State equations of the wagon, affine in the per-axle primary-suspension parameters.

    dx/dt = A(k1, c1) x + B(c1) u,  A(k1, c1) = A0 + sum_j (k1_j Ak[j] + c1_j Ac[j]),
    B(c1) = B0 + sum_j c1_j Bc[j],
    u = rail velocities under axles 1..4 [m/s] (gravity is handled by the equilibrium).

    The affine split is exact: each axle's k1 and c1 enter the generated equations only as
    the factor of one C and one R element.
    """

    params: WagonParams = WagonParams()

    @cached_property
    def _generated(self):
        p = self.params
        zero = np.zeros(N_AXLES)
        base = build_bond_graph(p, zero, zero).state_equations()
        Ak, Ac, Bc = [], [], []
        for j in range(N_AXLES):
            e = np.eye(N_AXLES)[j]
            Ak.append(build_bond_graph(p, e, zero).state_equations().A - base.A)
            se = build_bond_graph(p, zero, e).state_equations()
            Ac.append(se.A - base.A)
            Bc.append(se.B[:, 1:] - base.B[:, 1:])
        assert base.inputs == ("g",) + tuple(f"rail_velocity{j + 1}" for j in range(N_AXLES)), base.inputs
        assert tuple(s.replace(":I_", "_").replace(":C_", "_") for s in base.states) == STATE_NAMES, base.states
        return base, np.array(Ak), np.array(Ac), np.array(Bc)

    @property
    def A0(self) -> np.ndarray:
        """A with k1 = c1 = 0 on every axle, shape (14, 14)."""
        return self._generated[0].A

    @property
    def Ak(self) -> np.ndarray:
        """dA/dk1_j, shape (4, 14, 14), [1/(N/m)]."""
        return self._generated[1]

    @property
    def Ac(self) -> np.ndarray:
        """dA/dc1_j, shape (4, 14, 14)."""
        return self._generated[2]

    @property
    def B0(self) -> np.ndarray:
        """Input matrix of the rail velocities with c1 = 0, shape (14, 4)."""
        return self._generated[0].B[:, 1:]

    @property
    def Bc(self) -> np.ndarray:
        """dB/dc1_j, shape (4, 14, 4) (the dampers pass c1 * rail velocity)."""
        return self._generated[3]

    @property
    def B(self) -> np.ndarray:
        """Input matrix of the rail velocities at the parameters' c1, shape (14, 4)."""
        return self.B_of()

    def B_of(self, c1=None) -> np.ndarray:
        """Input matrix of the rail velocities for per-spring c1 (scalar or 4), shape (14, 4)."""
        c1 = np.broadcast_to(np.asarray(self.params.c1 if c1 is None else c1, dtype=float), (N_AXLES,))
        return self.B0 + np.tensordot(c1, self.Bc, 1)

    @property
    def B_gravity(self) -> np.ndarray:
        """Input column of g, shape (14,)."""
        return self._generated[0].B[:, 0]

    @property
    def states(self) -> tuple:
        return self._generated[0].states

    def A(self, k1=None, c1=None) -> np.ndarray:
        """System matrix for per-spring k1, c1 (scalars or per-axle arrays of 4), shape (14, 14)."""
        p = self.params
        k1 = np.broadcast_to(np.asarray(p.k1 if k1 is None else k1, dtype=float), (N_AXLES,))
        c1 = np.broadcast_to(np.asarray(p.c1 if c1 is None else c1, dtype=float), (N_AXLES,))
        return self.A0 + np.tensordot(k1, self.Ak, 1) + np.tensordot(c1, self.Ac, 1)

    # -- outputs ----------------------------------------------------------------------------
    def output_matrices(self, k1=None, c1=None):
        """y = C x + D u for the ride outputs; returns (names, C, D).

        Outputs: body vertical acceleration at the centre and above pivots 1, 2; bogie 1, 2
        vertical accelerations [m/s^2]; axle spring extensions 1..4 [m].
        """
        p = self.params
        A, B = self.A(k1, c1), self.B_of(c1)
        lw = p.body_half_pivot_distance

        def accelerations(M):
            """Rows of the output accelerations from the body/bogie momentum-rate rows of M (A or B)."""
            b1, b2 = P_BOGIE_BOUNCE
            return {
                "body_centre": M[P_BODY_BOUNCE] / p.body_mass,
                "body_pivot1": M[P_BODY_BOUNCE] / p.body_mass + lw * M[P_BODY_PITCH] / p.body_inertia,
                "body_pivot2": M[P_BODY_BOUNCE] / p.body_mass - lw * M[P_BODY_PITCH] / p.body_inertia,
                "bogie1": M[b1] / p.bogie_mass,
                "bogie2": M[b2] / p.bogie_mass,
            }

        rows, drows = accelerations(A), accelerations(B)
        names = list(rows) + [f"deflection_axle{j + 1}" for j in range(N_AXLES)]
        C = np.vstack(list(rows.values()) + [np.eye(N_STATES)[Q_AXLE[j]] for j in range(N_AXLES)])
        D = np.vstack(list(drows.values()) + [np.zeros(N_AXLES)] * N_AXLES)
        return names, C, D

    # -- analysis ---------------------------------------------------------------------------
    def invariants(self) -> np.ndarray:
        """The two invariants W (W @ A = 0 for every k1, c1), shape (2, 14).

        The spring displacements obey dq/dt = G v - (rail terms), with v the six velocities;
        G (8 x 6, rank 6: the kinematics of the pivot links, torsion springs and axles) has a
        two-dimensional left null space, and W = [0, null(G^T)].
        """
        p = self.params
        masses = np.array([p.body_mass, p.body_inertia, p.bogie_mass, p.bogie_inertia, p.bogie_mass, p.bogie_inertia])
        nm = N_MOMENTA
        G = self.A0[nm:, :nm] * masses[None, :]        # pure kinematics: entries 0, +-1, +-lever arms
        _, _, vt = np.linalg.svd(G.T)
        W = np.zeros((2, N_STATES))
        W[:, nm:] = vt[-2:]
        return W

    def static_equilibrium(self, k1=None, c1=None, g: float = GRAVITY) -> np.ndarray:
        """Static state under gravity on a level rail, reached from the unloaded state x = 0.

        At rest the momenta are zero; the displacements solve the momentum rows of
        A x = -B_g g together with the two invariants W x = 0 (the unloaded state has W x = 0,
        and W x is conserved when the rail is at rest), shape (14,).
        """
        A = self.A(k1, c1)
        W = self.invariants()
        # at rest the momenta vanish; the 6 momentum rows and the 2 invariants fix the 8 displacements
        nm = N_MOMENTA
        M = np.vstack([A[:nm, nm:], W[:, nm:] * np.abs(A[:nm, nm:]).max()])
        rhs = np.concatenate([-self.B_gravity[:nm] * g, np.zeros(2)])
        x = np.zeros(N_STATES)
        x[nm:] = np.linalg.solve(M, rhs)
        return x

    def modes(self, k1=None, c1=None):
        """Natural frequencies [Hz] and damping ratios of the 6 modes (ascending frequency).

        From the eigenvalues of A; the two zero eigenvalues of the invariants are dropped,
        and one of each complex pair kept (overdamped modes appear as two real roots and
        are reported with their geometric mean as ``|lambda|``).
        """
        lam = np.linalg.eigvals(self.A(k1, c1))
        lam = lam[np.argsort(np.abs(lam))][2:]
        wn, zeta = [], []
        used = np.zeros(lam.size, bool)
        for i, l in enumerate(lam):
            if used[i]:
                continue
            used[i] = True
            if abs(l.imag) > 1e-9 * abs(l):
                j = int(np.argmin(np.where(used, np.inf, np.abs(lam - l.conjugate()))))
                used[j] = True
                w = abs(l)
                wn.append(w)
                zeta.append(-l.real / w)
            else:
                rest = np.where(used | (np.abs(lam.imag) > 1e-9 * np.abs(lam)), np.inf, np.abs(lam.real - l.real))
                j = int(np.argmin(rest))
                used[j] = True
                w = np.sqrt(l.real * lam[j].real)
                wn.append(w)
                zeta.append(-(l.real + lam[j].real) / (2 * w))
        order = np.argsort(wn)
        return np.asarray(wn)[order] / (2 * np.pi), np.asarray(zeta)[order]

    def frf(self, frequency, wavelength_speed=None, k1=None, c1=None):
        """Steady-state complex amplitudes of the outputs per unit rail displacement amplitude.

        The rail is r(x) = cos(2 pi x / lambda); at speed V the axles see r(V t + d_j),
        frequency f = V / lambda. Parameters: ``frequency`` f [Hz], ``wavelength_speed`` V
        [m/s] (for the delays; None: all axles in phase). Returns (names, H) with H of shape
        (n_outputs,), complex, in output units per metre of rail amplitude, such that the
        output is Re(H exp(i 2 pi f t)).
        """
        w = 2 * np.pi * float(frequency)
        d = self.params.axle_delays
        phase = np.exp(1j * w * d / wavelength_speed) if wavelength_speed else np.ones(N_AXLES)
        u = 1j * w * phase                        # rail velocity amplitudes
        A = self.A(k1, c1)
        x = np.linalg.solve(1j * w * np.eye(A.shape[0]) - A, self.B_of(c1) @ u)
        names, C, D = self.output_matrices(k1, c1)
        return names, C @ x + D @ u


def default_model(**overrides) -> WagonModel:
    """``WagonModel(WagonParams(**overrides))``."""
    return WagonModel(replace(WagonParams(), **overrides))
