"""The welded model ``x[i+1] = F(x[i], u[i])`` (17 states, 7 torques).

The tool is welded to the flange (:func:`~drake_softcto.robot.models.
make_welded_plant`); the state is ``[q, qdot, F_e]``
(:mod:`drake_softcto.welded.layout`). One step of length ``dt``:

* arm, semi-implicit Euler: ``qddot+ = M^-1 (tau - ID_0 + J_v^T F+)``,
  ``qdot+ = qdot + dt qddot+``, ``q+ = q + dt qdot+``
  (:mod:`drake_softcto.welded.arm`);
* contact, linearly implicit (:mod:`drake_softcto.robot.
  linearly_implicit_contact`): the tip's end-of-step velocity is
  ``v+ = J_v (qdot + dt qddot+) = v_f + dt Lambda F+`` with the mobility
  ``Lambda = J_v M^-1 J_v^T``; ``F+`` is one Newton step of the implicit
  contact equation from ``F``, a single 3x3 solve per knot.

On a curved surface (``surface``, :mod:`~drake_softcto.contact.
surfaces`; the plane takes none of this): the start depth is the force's
component along the normal at the tip ``N(p)``, the normal law and the
friction use the normal at the tip's predicted end of step ``N_e =
N(p(q + dt w_pred))`` (``w_pred = qdot + dt qddot_F``), and the end depth
at ``v_p`` is the geometric one, ``d0 - (phi(p_pred) - phi(p))``: a depth
loss ``L = phi(p_pred) - phi(p) - dt N_e.v_p`` (the surface's curvature
and the arm's second-order motion over the step) subtracted ahead of the
linearly implicit step, whose matrix ``S`` stays the plane's at ``N_e``
(the loss is explicit). With ``N(p)`` alone and a first-order depth, the
force-implied depth of a circle on a 0.12 m cylinder drifted 1.4 mm from
the geometric one in 4 s (docs/results/surfaces.md). The plane's model
leaves the arm's second-order motion out (kept as it was).

Stability bound. The contact's spring and dampers are implicit, so they
bound nothing; the joint damping ``D`` of the URDF is explicit, stable for
``dt < 2 / lambda_max(M^-1 D)`` (:meth:`WeldedDynamics.max_time_step`,
checked against ``solver.dt`` at the start posture). There is no
unstable mode of the model itself: the free tool's tilt of the paper's
29-state model does not exist here.

Derivatives (:meth:`WeldedDynamics.linearize`): the arm's terms by Drake
AutoDiffXd (two inverse-dynamics passes, ``dJ/dq``, ``d(Jdot qdot)``),
the contact step by BatchDual on its task-space inputs ``(v_E, F, v_p)``
with the mobility's derivative contracted in closed form
(``d(Lambda delta) = dJ_v (M^-1 J_v^T delta) + J_v (d qddot+ - d
qddot_F)``, both from the inverse-dynamics passes), and the chain rule
vectorized over knots (on a curved surface BatchDual also through the
geometry: the tip and its predicted end seeded, ``dp_pred = J_v(q_pred)
(dq + dt dw_pred)``). The flange wrench the plan needs (the commanded
FRI wrench ``W_u`` of the paper's model) is the tool's inverse dynamics
(:func:`tool_wrench`), with its derivatives.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.math import RollPitchYaw, RotationMatrix

from drake_softcto.autodiff import BatchDual, ops
from drake_softcto.contact.force_model import ContactParameters
from drake_softcto.contact.surfaces import Surface, generic_frame
from drake_softcto.paper import layout as L
from drake_softcto.robot.frame_kinematics import Kinematics
from drake_softcto.robot.linearly_implicit_contact import (
    linearly_implicit_force,
    linearly_implicit_force_float,
)
from drake_softcto.robot.models import RobotModel
from drake_softcto.robot.tool_dynamics import (
    ToolInertia,
    rpy_rates_from_angular_velocity,
)
from drake_softcto.welded import layout as W
from drake_softcto.welded.arm import DrakeWeldedArm, WeldedArmTerms

_EYE3 = np.eye(3)
_TERM_FIELDS = ("M_inv", "J", "bias", "qddot", "p_WE", "R_WT")


def _vec(a: np.ndarray) -> tuple:
    return tuple(a[..., i] for i in range(3))


def _mat(a: np.ndarray) -> tuple:
    return tuple(tuple(a[..., i, j] for j in range(3)) for i in range(3))


def _skew(w: np.ndarray) -> np.ndarray:
    """``[w]x`` of (..., 3) vectors, (..., 3, 3)."""
    S = np.zeros(w.shape[:-1] + (3, 3))
    S[..., 0, 1], S[..., 0, 2] = -w[..., 2], w[..., 1]
    S[..., 1, 0], S[..., 1, 2] = w[..., 2], -w[..., 0]
    S[..., 2, 0], S[..., 2, 1] = -w[..., 1], w[..., 0]
    return S


def tool_wrench(R: tuple, w: tuple, w_dot: tuple, a_E: tuple, F: tuple,
                tool: ToolInertia) -> tuple:
    """``(tau_B, f_B)``: the flange's wrench on the tool at its base B
    (world), from the tool's motion and the contact force ``F`` at the tip
    (Newton-Euler about the centre of mass C, :mod:`~drake_softcto.robot.
    tool_dynamics` solved for the wrench)::

        f_B   = m (a_C - g) - F,
        tau_B = I_W w_dot + w x I_W w - r_CB x f_B - r_CE x F,
        a_C   = a_E + w_dot x r_EC + w x (w x r_EC).

    Scalar-generic (:mod:`drake_softcto.autodiff.ops`).
    """
    r_CE = ops.matvec(R, tool.p_CE_T)
    r_CB = ops.matvec(R, tool.p_CB_T)
    r_EC = ops.scale(-1.0, r_CE)
    a_C = ops.add(a_E, ops.cross(w_dot, r_EC),
                  ops.cross(w, ops.cross(w, r_EC)))
    f_B = tuple(tool.mass * (a_C[i] - tool.gravity[i]) - F[i]
                for i in range(3))

    def inertia_times(x):
        x_T = ops.matTvec(R, x)
        return ops.matvec(R, tuple(tool.inertia_T[i] * x_T[i]
                                   for i in range(3)))

    tau_B = ops.sub(ops.sub(ops.add(inertia_times(w_dot),
                                    ops.cross(w, inertia_times(w))),
                            ops.cross(r_CB, f_B)), ops.cross(r_CE, F))
    return tau_B + f_B


@dataclass
class WeldedLinearization:
    """Jacobians of a trajectory's steps: ``F_x`` (n, 17, 17), ``F_u``
    (n, 17, 7), ``x_next`` (n, 17); the tool-frame kinematics at knots
    0..n with their derivatives (``kinematics``); the flange wrench at
    knots 0..n-1 (``wrench`` (n, 6)) with ``wrench_x`` (n, 6, 17) and
    ``wrench_u`` (n, 6, 7)."""

    F_x: np.ndarray
    F_u: np.ndarray
    x_next: np.ndarray
    kinematics: Kinematics
    wrench: np.ndarray
    wrench_x: np.ndarray
    wrench_u: np.ndarray


@dataclass
class _Step:
    """Float intermediates of the step at n knots."""

    terms: WeldedArmTerms
    B: np.ndarray  # M^-1 J_v^T (n, 7, 3)
    mobility_dt: np.ndarray  # dt Lambda (n, 3, 3)
    v_E: np.ndarray  # J_v qdot (n, 3)
    w_pred: np.ndarray  # qdot + dt qddot_F (n, 7)
    v_pred: np.ndarray  # (n, 3)
    F_next: np.ndarray
    qddot_next: np.ndarray
    x_next: np.ndarray
    contact: tuple  # (F+ duals or values, S, Phi_v, keep)
    #: On a curved surface: the tip's Jacobian at the predicted end
    #: posture ``q + dt w_pred`` (n, 3, 7); else None.
    J_pred: np.ndarray | None = None


class WeldedDynamics:
    """The 17-state discrete model of one planning problem.

    Args:
        robot: the welded model (:func:`~drake_softcto.robot.models.
            make_welded_plant`).
        contact: the contact parameters.
        dt: time step [s] (``solver.dt``).
        horizon: number of intervals N (contexts for N+1 knots).
        kappa: signed path curvature at the knots (zeros if None).
        surface_normal: N in world (the plane's).
        arm: the arm backend (default :class:`~.arm.
            DrakeWeldedArm`).
        surface: a curved :class:`~drake_softcto.contact.surfaces.
            Surface` (the step then takes the surface's normals at the tip
            and at its predicted end and the geometric end depth, module
            docstring); None or a plane: ``surface_normal``.
    """

    nx, nu = W.NX, W.NU

    def __init__(self, robot: RobotModel, contact: ContactParameters,
                 dt: float, horizon: int, kappa=None,
                 surface_normal=(0.0, 0.0, 1.0), arm=None,
                 surface: Surface | None = None):
        if not (isinstance(horizon, int) and horizon >= 1):
            raise ValueError(f"solver.horizon must be an integer >= 1 "
                             f"(got {horizon!r})")
        if not (dt > 0.0 and math.isfinite(dt)):
            raise ValueError(f"solver.dt must be > 0 (got {dt!r})")
        self.robot, self.contact = robot, contact
        self.dt, self.horizon = float(dt), horizon
        self.tool = ToolInertia.from_parameters(robot.tool)
        self.arm = arm or DrakeWeldedArm(robot, horizon + 1)
        self.N = tuple(float(c) for c in surface_normal)
        self.surface = (None if surface is None or surface.kind == "plane"
                        else surface)
        kappa = np.zeros(horizon + 1) if kappa is None else np.asarray(
            kappa, dtype=float)
        if kappa.shape[0] == horizon:
            kappa = np.append(kappa, kappa[-1])
        if kappa.shape[0] < horizon + 1:
            raise ValueError(f"kappa needs {horizon} knot values "
                             f"(got {kappa.shape[0]})")
        self.kappa = kappa
        #: The last step at each knot: its ``(x, u)`` in row ``knot`` of
        #: ``_stepped_x``/``_stepped_u`` (``_stepped_ok`` where one was
        #: taken), and its arm terms, F+ and qddot+ in row ``knot`` of
        #: buffers made up front (grown together if a step comes past
        #: them: :meth:`_allocate_steps`, :meth:`_allocate_keys`).
        self._allocate_steps(horizon + 1)
        plant = robot.plant
        self.damping = np.array([
            plant.get_joint(j).default_damping()
            for j in plant.GetJointIndices(robot.iiwa)
            if plant.get_joint(j).num_velocities() == 1])

    def _allocate_steps(self, n: int) -> None:
        """Step buffers for knots 0..n-1 (keeping what they held)."""
        rows = WeldedArmTerms.empty(n)
        F_next, qddot_next = np.zeros((n, 3)), np.zeros((n, 7))
        if hasattr(self, "_step_rows"):
            m = self._step_F_next.shape[0]
            for name in _TERM_FIELDS:
                getattr(rows, name)[:m] = getattr(self._step_rows, name)
            F_next[:m] = self._step_F_next
            qddot_next[:m] = self._step_qddot_next
        self._step_rows = rows
        self._step_F_next, self._step_qddot_next = F_next, qddot_next
        self._allocate_keys(n)

    def _allocate_keys(self, n: int) -> None:
        """The step cache's keys for knots 0..n-1 (keeping those held),
        beside the step buffers of :meth:`_allocate_steps`."""
        keys = (np.zeros((n, W.NX)), np.zeros((n, W.NU)),
                np.zeros(n, dtype=bool))
        if hasattr(self, "_stepped_ok"):
            m = self._stepped_ok.shape[0]
            for new, old in zip(keys, (self._stepped_x, self._stepped_u,
                                       self._stepped_ok), strict=True):
                new[:m] = old
        self._stepped_x, self._stepped_u, self._stepped_ok = keys

    def forget_steps(self) -> None:
        """Drop the cached steps (after ``kappa`` changed in place)."""
        self._stepped_ok[:] = False

    def _remember_step(self, knot: int, x: np.ndarray, u: np.ndarray
                       ) -> None:
        """Record that the step buffers' row ``knot`` is the step from
        ``(x, u)`` (the buffers, keys included, already hold the row)."""
        self._stepped_x[knot] = x
        self._stepped_u[knot] = u
        self._stepped_ok[knot] = True

    def set_contact(self, contact: ContactParameters) -> None:
        """Model ``contact`` from now on (an estimate of the pad; the
        cached steps are dropped)."""
        self.contact = contact
        self.forget_steps()

    def _hits(self, knots, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Mask of the knots whose last step was from ``(x[i], u[i])``."""
        knots = np.asarray(knots, dtype=int).reshape(-1)
        n = knots.shape[0]
        hit = np.zeros(n, dtype=bool)
        inside = knots < self._stepped_ok.shape[0]
        k = knots[inside]
        hit[inside] = (self._stepped_ok[k]
                       & np.all(self._stepped_x[k] == x[:n][inside], axis=1)
                       & np.all(self._stepped_u[k] == u[:n][inside], axis=1))
        return hit

    def max_time_step(self, q: np.ndarray) -> float:
        """``2 / lambda_max(M^-1 D)`` at posture ``q`` (module doc)."""
        terms = self.arm.terms([0], q[None], np.zeros((1, 7)),
                               np.zeros((1, 7)), np.zeros((1, 3)))
        rates = np.linalg.eigvals(terms.M_inv[0] @ np.diag(self.damping))
        return 2.0 / float(np.max(rates.real))

    def check_time_step(self, q: np.ndarray) -> None:
        bound = self.max_time_step(q)
        if self.dt > bound:
            raise ValueError(
                f"solver.dt = {self.dt:g} s exceeds the stability bound "
                f"{bound:.4g} s of the welded model's explicit joint "
                "damping (see drake_softcto.welded.dynamics); use a "
                "smaller solver.dt (a larger solver.horizon)")

    # -- values ---------------------------------------------------------
    def _advance(self, terms: WeldedArmTerms, x: np.ndarray,
                 knots: np.ndarray, seed: bool) -> _Step:
        """The step at n knots from the float terms (``seed``: carry
        BatchDual derivatives w.r.t. ``(v_E, F, v_p)`` through the
        contact)."""
        dt = self.dt
        v, F = x[:, W.V], x[:, W.F]
        J_v = terms.J[:, 3:]
        B = terms.M_inv @ np.transpose(J_v, (0, 2, 1))
        mobility_dt = dt * (J_v @ B)
        v_E = (J_v @ v[:, :, None])[:, :, 0]
        w_pred = v + dt * terms.qddot
        v_pred = (J_v @ w_pred[:, :, None])[:, :, 0]
        mob, kappa = _mat(mobility_dt), self.kappa[knots]
        J_pred = None
        tips = np.zeros((x.shape[0], 0))
        if self.surface is not None:
            p_pred, J_pred = self.arm.tip_points(x[:, W.Q] + dt * w_pred)
            tips = np.hstack([terms.p_WE, p_pred])
        if seed:
            y = BatchDual.seed(np.hstack([v_E, F, v_pred, tips]))
            args = (tuple(y[3:6]), tuple(y[0:3]), tuple(y[6:9]))
            tips = y[9:]
        else:
            args = (_vec(F), _vec(v_E), _vec(v_pred))
            tips = tuple(tips.T)
        if self.surface is None:
            out = linearly_implicit_force(args[0], args[1], args[2], mob,
                                          kappa, dt, self.contact, self.N)
        else:
            N_k, N_e, loss = self._surface_terms(tuple(tips[:3]),
                                                 tuple(tips[3:]), args[2])
            out = linearly_implicit_force(args[0], args[1], args[2], mob,
                                          kappa, dt, self.contact, N_e,
                                          loss, N_k)
        F_next = (BatchDual.values(list(out[0])) if seed
                  else np.array(out[0], dtype=float).reshape(3, -1).T)
        qddot_next = terms.qddot + (B @ (F_next - F)[:, :, None])[:, :, 0]
        x_next = np.empty_like(x)
        x_next[:, W.V] = v + dt * qddot_next
        x_next[:, W.Q] = x[:, W.Q] + dt * x_next[:, W.V]
        x_next[:, W.F] = F_next
        return _Step(terms, B, mobility_dt, v_E, w_pred, v_pred, F_next,
                     qddot_next, x_next, out, J_pred)

    def _surface_terms(self, p: tuple, p_pred: tuple, v_pred: tuple
                       ) -> tuple:
        """``(N_k, N_e, L)`` of a step on a curved surface: the normals at
        the tip ``p`` and at its predicted end ``p_pred = p(q + dt
        w_pred)``, and the depth loss ``L = phi(p_pred) - phi(p) - dt
        N_e.v_pred`` that makes the end-of-step depth at ``v_pred`` the
        geometric one, ``d0 - (phi(p_pred) - phi(p))`` (module doc).
        Scalar-generic."""
        surface = self.surface
        N_k, inv_k = generic_frame(surface, p)
        N_e, inv_e = generic_frame(surface, p_pred)
        loss = (1.0 / inv_e - 1.0 / inv_k
                - self.dt * ops.dot(N_e, v_pred))
        return N_k, N_e, loss

    def _step_terms(self, knots, x: np.ndarray, u: np.ndarray
                    ) -> WeldedArmTerms:
        """The arm's terms of steps ``(x[i], u[i])`` at ``knots``: those a
        step just computed at the same knot, state and input are reused
        (a rollout's cost and its linearization revisit every step)."""
        knots = np.asarray(knots).reshape(-1)
        out = WeldedArmTerms.empty(knots.size)
        hit = self._hits(knots, x, u)
        if hit.any():
            for name in _TERM_FIELDS:
                getattr(out, name)[hit] = getattr(self._step_rows,
                                                  name)[knots[hit]]
        if not hit.all():
            m = np.flatnonzero(~hit)
            fresh = self.arm.terms(knots[m], x[m][:, W.Q], x[m][:, W.V],
                                   u[m], x[m][:, W.F])
            for name in _TERM_FIELDS:
                getattr(out, name)[m] = getattr(fresh, name)
        return out

    def step(self, x: np.ndarray, u: np.ndarray, knot: int = 0
             ) -> np.ndarray:
        """One step (:meth:`_advance` on one knot, in 1-D arrays and
        floats: the rollouts' hot path; its terms are cached for the
        linearization)."""
        x = np.asarray(x, dtype=float)
        u = np.asarray(u, dtype=float)
        q, v, F = x[W.Q], x[W.V], x[W.F]
        if knot >= self._step_F_next.shape[0]:
            self._allocate_steps(2 * (knot + 1))
        rows = self._step_rows
        self.arm.terms_at(knot, q, v, u, F, rows, knot)
        dt = self.dt
        J_v, qddot = rows.J[knot, 3:], rows.qddot[knot]
        B = rows.M_inv[knot] @ J_v.T
        v_pred = (J_v @ (v + dt * qddot)).tolist()
        N, loss, N_k = self.N, 0.0, None
        if self.surface is not None:
            p_pred = self.arm.tip_points((q + dt * (v + dt * qddot))[None])[0]
            N_k, N, loss = self._surface_terms(
                tuple(rows.p_WE[knot].tolist()), tuple(p_pred[0].tolist()),
                tuple(v_pred))
        F_next = np.array(linearly_implicit_force_float(
            F.tolist(), (J_v @ v).tolist(), v_pred,
            (dt * (J_v @ B)).tolist(), float(self.kappa[knot]), dt,
            self.contact, N, loss, N_k))
        qddot_next = qddot + B @ (F_next - F)
        self._step_F_next[knot], self._step_qddot_next[knot] = (
            F_next, qddot_next)
        self._remember_step(int(knot), x, u)
        v_next = v + dt * qddot_next
        return np.concatenate([q + dt * v_next, v_next, F_next])

    def _stepped(self, knots: np.ndarray, x: np.ndarray, u: np.ndarray
                 ) -> tuple | None:
        """``(terms, F+, qddot+)`` at ``knots`` as the last :meth:`step`
        calls there left them (a rollout's), or None unless every knot
        was stepped from the same state and input."""
        knots = np.asarray(knots).reshape(-1)
        if not self._hits(knots, x, u).all():
            return None
        rows = self._step_rows
        return (WeldedArmTerms(*(getattr(rows, name)[knots]
                                 for name in _TERM_FIELDS)),
                self._step_F_next[knots], self._step_qddot_next[knots])

    def rollout(self, x0: np.ndarray, u_trj: np.ndarray) -> np.ndarray:
        x0 = L.check(x0, W.NX, "x0")
        u_trj = L.check(u_trj, W.NU, "u_trj")
        x_trj = np.empty((u_trj.shape[0] + 1, W.NX))
        x_trj[0] = x0
        for i, u in enumerate(u_trj):
            x_trj[i + 1] = self.step(x_trj[i], u, i)
        return x_trj

    def quasi_static_input(self, x: np.ndarray, knot: int = 0
                           ) -> np.ndarray:
        """Torques with ``qddot = 0`` at state ``x`` (with ``qdot = 0`` and
        a normal force, the step then keeps ``x``)."""
        terms = self.arm.terms([knot], x[None, W.Q], x[None, W.V],
                               np.zeros((1, 7)), x[None, W.F])
        # With zero torques qddot = M^-1 (J_v^T F - ID_0): cancel it.
        return -np.linalg.solve(terms.M_inv[0], terms.qddot[0])

    # -- kinematics and the wrench (float) -------------------------------
    def kinematics(self, x: np.ndarray, first_knot: int = 0) -> Kinematics:
        """Float tool-frame kinematics at every knot of ``x``."""
        n1 = x.shape[0]
        terms = self.arm.terms(first_knot + np.arange(n1), x[:, W.Q],
                               x[:, W.V])
        return self._kinematics(terms, x)

    @staticmethod
    def _kinematics(terms: WeldedArmTerms, x: np.ndarray,
                    J_q: np.ndarray | None = None) -> Kinematics:
        V_WE = np.einsum("nij,nj->ni", terms.J, x[:, W.V])
        kin = Kinematics(terms.p_WE, terms.R_WT, V_WE[:, :3], V_WE[:, 3:],
                         terms.p_WE, terms.R_WT)
        if J_q is None:
            return kin
        n1 = x.shape[0]
        J_w, J_v = terms.J[:, :3], terms.J[:, 3:]
        kin.p_WE_x = np.concatenate([J_v, np.zeros((n1, 3, 7))], axis=2)
        # dR/dq_k = [J_w[:, k]]x R.
        dR = np.einsum("nkab,nbc->nack",
                       _skew(np.transpose(J_w, (0, 2, 1))), terms.R_WT)
        kin.R_WT_x = np.concatenate([dR.reshape(n1, 9, 7),
                                     np.zeros((n1, 9, 7))], axis=2)
        kin.V_WE_x = np.concatenate(
            [np.einsum("nrjk,nj->nrk", J_q, x[:, W.V]), terms.J], axis=2)
        return kin

    def wrench(self, x_trj: np.ndarray, u_trj: np.ndarray) -> np.ndarray:
        """The flange wrench ``W_u`` (n, 6) of each step (float)."""
        return self.kinematics_and_wrench(x_trj, u_trj)[1]

    def kinematics_and_wrench(self, x_trj: np.ndarray, u_trj: np.ndarray,
                              first_knot: int = 0
                              ) -> tuple[Kinematics, np.ndarray]:
        """Float kinematics at knots ``k0..k0+n`` and the wrench of steps
        ``k0..k0+n-1`` (``k0 = first_knot``), from one evaluation of the
        arm's terms per knot."""
        n = u_trj.shape[0]
        knots = first_knot + np.arange(n)
        stepped = self._stepped(knots, x_trj[:n], u_trj)
        if stepped is None:
            s = self._advance(self._step_terms(knots, x_trj[:n], u_trj),
                              x_trj[:n], knots, False)
            stepped = (s.terms, s.F_next, s.qddot_next)
        last = self.arm.terms([first_knot + n], x_trj[n:, W.Q],
                              x_trj[n:, W.V])
        kin = self._kinematics(self._stack(stepped[0], last), x_trj[:n + 1])
        P = self._wrench_inputs(*stepped, x_trj[:n])
        return kin, np.stack(self._wrench_of(list(P.T)), axis=1)

    @staticmethod
    def _stack(terms: WeldedArmTerms, last: WeldedArmTerms
               ) -> WeldedArmTerms:
        return WeldedArmTerms(*(np.concatenate([getattr(terms, f),
                                                getattr(last, f)])
                                for f in _TERM_FIELDS))

    @staticmethod
    def _wrench_inputs(terms: WeldedArmTerms, F_next: np.ndarray,
                       qddot_next: np.ndarray, x: np.ndarray) -> np.ndarray:
        """``[R (9), w, w_dot, a_E, F+]`` (n, 21) of the wrench of steps
        from ``x`` with ``terms``, ending at ``F+`` and ``qddot+``."""
        A = np.einsum("nij,nj->ni", terms.J, qddot_next) + terms.bias
        w = np.einsum("nij,nj->ni", terms.J[:, :3], x[:, W.V])
        n = x.shape[0]
        return np.hstack([terms.R_WT.reshape(n, 9), w, A, F_next])

    def _wrench_of(self, P) -> list:
        R = (tuple(P[0:3]), tuple(P[3:6]), tuple(P[6:9]))
        return list(tool_wrench(R, tuple(P[9:12]), tuple(P[12:15]),
                                tuple(P[15:18]), tuple(P[18:21]),
                                self.tool))

    # -- derivatives -------------------------------------------------------
    def linearize(self, x_trj: np.ndarray, u_trj: np.ndarray,
                  first_knot: int = 0) -> WeldedLinearization:
        """Jacobians of every step of a trajectory (module docstring);
        ``x_trj`` (n+1) and ``u_trj`` (n) may be a window starting at
        ``first_knot``."""
        x_trj = L.check(x_trj, W.NX, "x_trj")
        u_trj = L.check(u_trj, W.NU, "u_trj")
        n, dt = u_trj.shape[0], self.dt
        if x_trj.shape[0] != n + 1:
            raise ValueError(f"x_trj needs {n + 1} knots for {n} inputs "
                             f"(got {x_trj.shape[0]})")
        knots = first_knot + np.arange(n)
        x = x_trj[:n]
        q, v, F = x[:, W.Q], x[:, W.V], x[:, W.F]
        terms = self._step_terms(knots, x, u_trj)
        s = self._advance(terms, x, knots, True)
        F_next_dual, S, phi_v, keep = s.contact
        M_inv, J = terms.M_inv, terms.J
        J_v = J[:, 3:]
        d = self.arm.derivatives(q, v, [(terms.qddot, F),
                                        (s.qddot_next, s.F_next)], M_inv,
                                 J=J)
        last_terms = self.arm.terms([first_knot + n], x_trj[n:, W.Q],
                                    x_trj[n:, W.V])
        last = self.arm.derivatives(x_trj[n:, W.Q], x_trj[n:, W.V], None,
                                    None, J=last_terms.J)
        d_a0, d_qn = d.qddot_x[:, 0], d.qddot_x[:, 1]
        J_v_q = d.J_q[:, 3:]
        # Inputs of the contact step w.r.t. z = (q, qdot, F, tau).
        nz = W.NX + W.NU
        dy = np.zeros((n, 9 if s.J_pred is None else 15, nz))
        if s.J_pred is not None:  # the tips now and at the predicted end
            dy[:, 9:12, 0:7] = J_v
            dq_pred = np.zeros((n, 7, nz))  # d(q + dt w_pred) / dz
            dq_pred[:, :, :14] = dt * dt * d_a0
            dq_pred[:, :, 7:14] += dt * np.eye(7)
            dq_pred[:, :, 0:7] += np.eye(7)
            dq_pred[:, :, 14:17] = dt * dt * s.B
            dq_pred[:, :, 17:] = dt * dt * M_inv
            dy[:, 12:15] = s.J_pred @ dq_pred
        dy[:, 0:3, 0:7] = np.einsum("nrjk,nj->nrk", J_v_q, v)
        dy[:, 0:3, 7:14] = J_v
        dy[:, 3:6, 14:17] = _EYE3
        J_v_da0 = J_v @ d_a0
        dy[:, 6:9, 0:7] = (np.einsum("nrjk,nj->nrk", J_v_q, s.w_pred)
                           + dt * J_v_da0[:, :, :7])
        dy[:, 6:9, 7:14] = J_v + dt * J_v_da0[:, :, 7:]
        dy[:, 6:9, 14:17] = s.mobility_dt
        dy[:, 6:9, 17:] = dt * (J_v @ M_inv)
        dF_next = BatchDual.jacobian(list(F_next_dual)) @ dy
        # The mobility's derivative, contracted with delta = F+ - F.
        B_delta = np.einsum("nij,nj->ni", s.B, s.F_next - F)
        dL_delta = dt * (np.einsum("nrjk,nj->nrk", J_v_q, B_delta)
                         + J_v @ (d_qn[:, :, :7] - d_a0[:, :, :7]))
        # S and Phi' as (3, 3, n) values of the batch: per knot (n, 3, 3).
        S_inv_phi = np.linalg.solve(np.moveaxis(np.array(S), 2, 0),
                                    np.moveaxis(np.array(phi_v), 2, 0))
        keep = np.asarray(keep, dtype=bool).reshape(-1)
        dF_next[:, :, 0:7] += np.where(
            keep[:, None, None],
            S_inv_phi @ dL_delta, 0.0)
        d_qddot = np.zeros((n, 7, nz))
        d_qddot[:, :, :14] = d_qn
        d_qddot[:, :, 17:] = M_inv
        d_qddot += s.B @ dF_next
        d_v = dt * d_qddot
        d_v[:, :, 7:14] += np.eye(7)
        d_q = dt * d_v
        d_q[:, :, 0:7] += np.eye(7)
        Z = np.concatenate([d_q, d_v, dF_next], axis=1)
        # Kinematics at knots 0..n (cost) and the wrench (constraints).
        kin = self._kinematics(self._stack(terms, last_terms), x_trj,
                               np.concatenate([d.J_q, last.J_q]))
        wrench, dW = self._wrench_derivatives(s, x, d, d_qddot, dF_next,
                                              kin)
        return WeldedLinearization(Z[:, :, :W.NX], Z[:, :, W.NX:],
                                   s.x_next, kin, wrench, dW[:, :, :W.NX],
                                   dW[:, :, W.NX:])

    def _wrench_derivatives(self, s: _Step, x, d, d_qddot, dF_next, kin
                            ) -> tuple[np.ndarray, np.ndarray]:
        n = x.shape[0]
        nz = W.NX + W.NU
        P = BatchDual.seed(self._wrench_inputs(s.terms, s.F_next,
                                               s.qddot_next, x))
        out = self._wrench_of(P)
        values = BatchDual.values(out)
        dW_dP = BatchDual.jacobian(out)  # (n, 6, 21)
        dP = np.zeros((n, 21, nz))
        dP[:, 0:9, :14] = kin.R_WT_x[:n]
        dP[:, 9:12, :14] = kin.V_WE_x[:n, :3]
        J, J_q = s.terms.J, d.J_q
        dA = J @ d_qddot
        dA[:, :, 0:7] += np.einsum("nrjk,nj->nrk", J_q, s.qddot_next)
        dA[:, :, :14] += d.bias_x
        dP[:, 12:18] = dA
        dP[:, 18:21] = dF_next
        return values, dW_dP @ dP

    # -- the paper's layout ------------------------------------------------
    def to_paper_layout(self, x_trj: np.ndarray, u_trj: np.ndarray,
                        kinematics: Kinematics | None = None,
                        wrench: np.ndarray | None = None,
                        orientation: bool = True
                        ) -> tuple[np.ndarray, np.ndarray]:
        """The plan in the paper's 29-state / 13-input layout.

        The tool's states are the forward kinematics of the arm (tip
        position and velocity, RollPitchYaw of ``R_WT`` and its rates), the
        wrench ``W_u`` the tool's inverse dynamics (:func:`tool_wrench`),
        and ``tau_u = tau``: the arm-alone equation ``M_a qddot + h_a =
        tau_u - J_B^T W_u`` and the welded ``M qddot + h = tau + J_E^T F``
        differ exactly by the tool's Newton-Euler equation.
        ``kinematics`` and ``wrench``: those of
        :meth:`kinematics_and_wrench` for the same trajectory, if known.
        ``orientation = False``: the RollPitchYaw states and rates are
        left NaN (a per-knot conversion; the constraint sets do not read
        them).
        """
        n1 = x_trj.shape[0]
        if kinematics is None or wrench is None:
            kinematics, wrench = self.kinematics_and_wrench(x_trj, u_trj)
        kin = kinematics
        x29 = np.zeros((n1, L.NX))
        x29[:, L.Q], x29[:, L.V] = x_trj[:, W.Q], x_trj[:, W.V]
        x29[:, L.P_E], x29[:, L.V_E] = kin.p_WE, kin.v_WE
        x29[:, L.F] = x_trj[:, W.F]
        if orientation:
            for i in range(n1):
                rpy = RollPitchYaw(RotationMatrix(kin.R_WT[i])).vector()
                x29[i, L.RPY] = rpy
                x29[i, L.RPY_DOT] = rpy_rates_from_angular_velocity(
                    tuple(rpy), tuple(kin.w_WT[i]))
        else:
            x29[:, L.RPY] = x29[:, L.RPY_DOT] = np.nan
        u13 = np.zeros((u_trj.shape[0], L.NU))
        u13[:, L.W_U] = wrench
        u13[:, L.TAU_U] = u_trj
        return x29, u13
