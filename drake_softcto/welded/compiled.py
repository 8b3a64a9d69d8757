"""The welded model with Pinocchio's C++ and a compiled per-knot core.

``model.derivatives: compiled`` (the welded default): the equations of
:mod:`~drake_softcto.welded.dynamics` with the fewest library calls
per knot and the rest compiled by numba
(:mod:`~drake_softcto.welded.kernels`):

* step (the rollouts' hot path): ``crba`` (``M`` with the rotor
  inertias, the joint placements and Jacobians), the tip's frame
  Jacobian and placement, ``nonLinearEffects``; one compiled call for
  the Cholesky solves, the contact step, the update and the bias
  ``Jdot qdot`` the cost's wrench needs, writing the knot's terms (the
  Cholesky factor of ``M`` among them) into the step buffer;
* linearization: the step's terms from the buffer (DDP linearizes the
  trajectory it just rolled out; a knot the rollout did not visit with
  the same state and input is stepped first), ``M^-1`` from the
  factor, and ``computeRNEADerivatives`` at ``qddot0`` and at ``qddot+``
  (``d qddot = -M^-1 (dRNEA - dJ_v^T F, dRNEA/dqdot + D)`` with the
  start and the end force; RNEA's ``qdot`` derivative does not depend
  on the acceleration); ``dJ/dq``, ``db/d(q, qdot)``, the contact's
  partials and the chain rule compiled.

Equal to the Drake AutoDiff reference to round-off (values and
derivatives, every normal law; ``tests/welded/test_compiled.py``).
"""

from __future__ import annotations

import sys
import time
from types import SimpleNamespace

import numpy as np

from drake_softcto.contact import surfaces
from drake_softcto.contact.compiled import law_parameters
from drake_softcto.contact.surfaces import Surface
from drake_softcto.paper import layout as L
from drake_softcto.robot.frame_kinematics import Kinematics
from drake_softcto.welded import kernels
from drake_softcto.welded import layout as W
from drake_softcto.welded.arm import WeldedArmTerms
from drake_softcto.welded.arm_pinocchio import PinocchioWeldedArm
from drake_softcto.welded.dynamics import (
    _TERM_FIELDS,
    WeldedDynamics,
    WeldedLinearization,
)

_NO_BOUNDS = np.zeros((2, W.NU))
#: Whether this process has compiled (or loaded) the kernels.
_WARM = False
_NO_GAIN = np.zeros((1, W.NU, W.NX))


class CompiledWeldedDynamics(WeldedDynamics):
    """:class:`~drake_softcto.welded.dynamics.WeldedDynamics` with
    the compiled step and linearization (module docstring); the other
    methods are the parent's, on the Pinocchio arm backend."""

    def __init__(self, robot, contact, dt: float, horizon: int,
                 kappa=None, surface_normal=(0.0, 0.0, 1.0), arm=None,
                 surface: Surface | None = None):
        arm = arm or PinocchioWeldedArm(robot, horizon + 1)
        if not isinstance(arm, PinocchioWeldedArm):
            raise ValueError("the compiled welded model needs the "
                             "Pinocchio arm (model.derivatives: compiled)")
        super().__init__(robot, contact, dt, horizon, kappa,
                         surface_normal, arm, surface)
        self._prm = law_parameters(contact)
        #: The surface for the kernels (:meth:`~drake_softcto.contact.
        #: surfaces.Surface.parameters`; kind 0: the plane's ``N``).
        self._surf = (np.zeros(surfaces.NUM_PARAMETERS)
                      if self.surface is None
                      else self.surface.parameters())
        #: The step's scratch (:data:`~drake_softcto.welded.kernels.
        #: WORK_SIZE`), its predicted end posture and tip as views.
        self._work = np.zeros(kernels.WORK_SIZE)
        self._q_pred = self._work[kernels.W_Q_PRED:kernels.W_Q_PRED + 7]
        self._p_pred = self._work[kernels.W_P_PRED:kernels.W_P_PRED + 3]
        self._one_x, self._one_u = np.zeros((2, W.NX)), np.zeros((1, W.NU))
        self._normal = np.array(self.N)
        pin = arm.pin
        self._pin, self._model, self._data = pin, arm.model, arm.data
        self._tip = arm._tip
        self._LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        self._WORLD = pin.Convention.WORLD
        self._arm_damping = np.ascontiguousarray(arm.damping)
        self._set_step_params()
        t = self.tool
        #: ``[m, p_CE_T, p_CB_T, I_T, g]`` (:func:`~drake_softcto.welded.
        #: kernels.tool_wrench`).
        self._tool_consts = np.array((t.mass,) + t.p_CE_T + t.p_CB_T
                                     + t.inertia_T + t.gravity)
        _warm_up(self)

    def set_contact(self, contact) -> None:
        super().set_contact(contact)
        self._prm = law_parameters(contact)
        self._set_step_params()

    def _set_step_params(self) -> None:
        """The step kernel's constants (:func:`~drake_softcto.welded.
        kernels.step_params`) from the model's and the contact law's."""
        self._params = kernels.step_params(self.dt, self.N,
                                           self._arm_damping, self._prm,
                                           self._surf)

    # -- the step buffer ------------------------------------------------------
    def _allocate_steps(self, n: int) -> None:
        """One buffer row per knot (:func:`~drake_softcto.welded.
        kernels.step`) with the parent's step rows as views of
        it (kept when grown)."""
        K = kernels
        buf = np.zeros((n, K.BUF_WIDTH))
        old = getattr(self, "_buf", None)
        if old is not None:
            buf[:old.shape[0]] = old
        self._buf = buf

        def view(start, shape):
            size = int(np.prod(shape))
            out = buf[:, start:start + size].reshape((n,) + shape)
            assert np.shares_memory(out, buf)
            return out

        # The step's terms the linearization and the wrench read (not
        # ``M^-1``: the linearization has it from ABA's derivatives).
        self._step_rows = SimpleNamespace(
            J=view(K.BUF_J, (6, 7)), bias=view(K.BUF_BIAS, (6,)),
            qddot=view(K.BUF_QDDOT, (7,)), p_WE=view(K.BUF_P, (3,)),
            R_WT=view(K.BUF_R, (3, 3)))
        self._step_F_next = view(K.BUF_F_NEXT, (3,))
        self._step_qddot_next = view(K.BUF_QDDOT_NEXT, (7,))
        self._allocate_keys(n)

    def _allocate_keys(self, n: int) -> None:
        """The step cache's keys: the states and inputs as columns of the
        step buffer (the kernel writes them with the row), ``ok`` beside
        it (kept when grown)."""
        ok = np.zeros(n, dtype=bool)
        old = getattr(self, "_stepped_ok", None)
        if old is not None:
            ok[:old.shape[0]] = old
        K = kernels
        self._stepped_x = self._buf[:, K.BUF_KEY_X:K.BUF_KEY_X + W.NX]
        self._stepped_u = self._buf[:, K.BUF_KEY_U:K.BUF_KEY_U + W.NU]
        self._stepped_ok = ok

    def _hits(self, knots, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """The parent's mask, compiled (:func:`~drake_softcto.welded.
        kernels.step_hits`)."""
        knots = np.asarray(knots, dtype=np.int64).reshape(-1)
        n = knots.shape[0]
        hit = np.empty(n, dtype=np.bool_)
        c = np.ascontiguousarray
        kernels.step_hits(self._buf, self._stepped_ok, knots,
                          c(x[:n], dtype=float), c(u[:n], dtype=float), hit)
        return hit

    # -- values -------------------------------------------------------------
    def _step_into(self, i: int, knot: int, x_trj, u_trj, u_ff, x_bar, K,
                   bounds) -> bool:
        """Step ``i`` of a rollout at ``knot``, in place (:func:`~drake_softcto.
        welded.kernels.step`): four Pinocchio calls, one compiled
        call. ``bounds``: None or the (2, 7) array of input bounds."""
        pin, model, data = self._pin, self._model, self._data
        q = x_trj[i, :7]
        M = pin.crba(model, data, q, self._WORLD)
        J_pin = pin.getFrameJacobian(model, data, self._tip, self._LWA)
        X = pin.updateFramePlacement(model, data, self._tip).homogeneous
        nle = pin.nonLinearEffects(model, data, q, x_trj[i, 7:14])
        flags = 0
        if K is None:
            K = _NO_GAIN
        else:
            flags = kernels.FEEDBACK
        if bounds is None:
            bounds = _NO_BOUNDS
        else:
            flags |= kernels.BOUNDED
        if self.surface is not None:  # the tip at the predicted end
            kernels.step(M, J_pin, X, nle, i, knot, x_trj, u_trj, u_ff,
                         x_bar, K, bounds, flags | 1 << kernels.MODE_SHIFT,
                         self._params, self.kappa, self._buf, self._work)
            self._p_pred[:] = self.arm.tip_point(self._q_pred)
            flags |= 2 << kernels.MODE_SHIFT
        ok = kernels.step(M, J_pin, X, nle, i, knot, x_trj, u_trj, u_ff,
                          x_bar, K, bounds, flags, self._params, self.kappa,
                          self._buf, self._work)
        self._stepped_ok[knot] = ok  # the kernel wrote the keys
        return ok

    def step(self, x: np.ndarray, u: np.ndarray, knot: int = 0
             ) -> np.ndarray:
        knot = int(knot)
        if not 0 <= knot < self.kappa.shape[0]:
            raise ValueError(f"knot {knot} is outside the horizon "
                             f"(0..{self.kappa.shape[0] - 1})")
        if knot >= self._buf.shape[0]:
            self._allocate_steps(2 * (knot + 1))
        if not self._step_one(x, u, knot):
            raise ArithmeticError("the step is not finite (or the mass "
                                  "matrix not positive definite)")
        return self._one_x[1].copy()

    def _step_one(self, x: np.ndarray, u: np.ndarray, knot: int) -> bool:
        """One step from ``(x, u)`` at ``knot`` on the scratch rows
        ``_one_x`` (2, NX) and ``_one_u`` (1, NU): its row of the step
        buffer written, the new state in ``_one_x[1]``."""
        x_trj, u_trj = self._one_x, self._one_u
        x_trj[0] = x
        u_trj[0] = u
        return self._step_into(0, knot, x_trj, u_trj, u_trj, x_trj, None,
                               None)

    def _step_or_nan(self, x: np.ndarray, u: np.ndarray, knot: int
                     ) -> None:
        """Step ``knot`` from ``(x, u)`` into the step buffer; a step that
        fails leaves NaN in its row's terms (and the linearization
        built on them), as the derivatives of a non-finite state are."""
        if not self._step_one(x, u, knot):
            self._buf[knot, :kernels.BUF_KEY_X] = np.nan
            self._buf[knot, kernels.BUF_L:] = np.nan

    def rollout(self, x0: np.ndarray, u_trj: np.ndarray) -> np.ndarray:
        x0 = L.check(x0, W.NX, "x0")
        u_trj = np.ascontiguousarray(L.check(u_trj, W.NU, "u_trj"))
        out = self.rollout_closed_loop(x0, u_trj)
        if out is None:
            raise ArithmeticError("the rollout is not finite")
        return out[0]

    def rollout_closed_loop(self, x0, u_ff, x_bar=None, K=None,
                            bounds=None):
        """``(x, u)`` of ``u[i] = clip(u_ff[i] + K[i] (x[i] - x_bar[i]))``
        from ``x0`` (DDP's forward pass, :meth:`~drake_softcto.solvers.
        ddp.DDPSolver.rollout`), or None when a step is not finite."""
        n = u_ff.shape[0]
        if n > self.kappa.shape[0]:
            raise ValueError(f"{n} steps exceed the horizon's "
                             f"{self.kappa.shape[0]} knots")
        if n > self._buf.shape[0]:
            self._allocate_steps(n)
        x = np.empty((n + 1, W.NX))
        x[0] = x0
        u = np.empty((n, W.NU))
        c = np.ascontiguousarray
        u_ff = c(u_ff, dtype=float)
        if K is not None:
            x_bar, K = c(x_bar, dtype=float), c(K, dtype=float)
        else:
            x_bar = x
        if bounds is not None:
            bounds = np.array(bounds, dtype=float).reshape(2, W.NU)
        for i in range(n):
            if not self._step_into(i, i, x, u, u_ff, x_bar, K, bounds):
                return None
        return x, u

    def kinematics_and_wrench(self, x_trj: np.ndarray, u_trj: np.ndarray,
                              first_knot: int = 0) -> tuple:
        """As the parent's, from the step buffer (knots the last steps
        did not visit with these states and inputs are stepped first)."""
        n = u_trj.shape[0]
        knots = first_knot + np.arange(n)
        miss = np.flatnonzero(~self._hits(knots, x_trj[:n], u_trj))
        for i in miss:
            self.step(x_trj[i], u_trj[i], int(knots[i]))
        rows = self._step_rows
        at = slice(first_knot, first_knot + n)
        J = np.empty((n + 1, 6, 7))
        p_WE, R_WT = self._frames_and_last(rows.J[at], rows.p_WE[at],
                                           rows.R_WT[at], x_trj[n, W.Q], J)
        V_WE = np.matmul(J, x_trj[:n + 1, W.V, None])[:, :, 0]
        kin = Kinematics(p_WE, R_WT, V_WE[:, :3], V_WE[:, 3:], p_WE, R_WT)
        wrench = np.empty((n, 6))
        kernels.wrench_values(R_WT[:n], J[:n],
                              np.ascontiguousarray(x_trj[:n]),
                              self._step_qddot_next[at], rows.bias[at],
                              self._step_F_next[at], self._tool_consts,
                              wrench)
        return kin, wrench

    def _frames_and_last(self, J_n, p_n, R_n, q_last: np.ndarray,
                         J: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The tip's frame at n knots and at posture ``q_last`` after
        them: ``J`` (n + 1, 6, 7) filled in place, ``(p_WE, R_WT)`` new
        (n + 1 rows; they go into a returned :class:`Kinematics`)."""
        n = J_n.shape[0]
        p_WE, R_WT = np.empty((n + 1, 3)), np.empty((n + 1, 3, 3))
        J[:n], p_WE[:n], R_WT[:n] = J_n, p_n, R_n
        self._frame_terms(q_last, J[n], p_WE[n], R_WT[n])
        return p_WE, R_WT

    def _frame_terms(self, q: np.ndarray, J: np.ndarray, p_WE: np.ndarray,
                     R_WT: np.ndarray) -> None:
        """The tip's ``[J_w; J_v]``, ``p_WE`` and ``R_WT`` at posture ``q``
        into the given rows (three Pinocchio calls)."""
        pin, model, data = self._pin, self._model, self._data
        pin.computeJointJacobians(model, data, q)
        kernels.frame_terms(
            pin.getFrameJacobian(model, data, self._tip, self._LWA),
            pin.updateFramePlacement(model, data, self._tip).homogeneous,
            J, p_WE, R_WT)

    # -- derivatives ---------------------------------------------------------
    def _workspace(self, n: int) -> SimpleNamespace:
        """The linearization's intermediates for n steps (rows of buffers
        made once per horizon and grown when needed: fresh arrays of
        these sizes on every call cost page faults that the arithmetic
        does not). Nothing returned by :meth:`linearize` lives here."""
        ws = getattr(self, "_ws", None)
        if ws is None or ws.n < n:
            m = max(n, 2 * ws.n if ws is not None else n)
            e, z = np.empty, np.zeros
            ws = SimpleNamespace(
                n=m, terms=WeldedArmTerms.empty(m), dtau_dq0=e((m, 7, 7)),
                dtau_dq=e((m, 7, 7)),
                dtau_dv=e((m, 7, 7)), F_next=e((m, 3)),
                qddot_next=e((m, 7)), B=e((m, 7, 3)), mob=e((m, 3, 3)),
                w_pred=e((m, 7)), dF_dy=e((m, 3, 9)),
                S_inv_phi=e((m, 3, 3)), keep=e(m, dtype=np.bool_),
                N_k=z((m, 3)), N_e=z((m, 3)), dN_k=z((m, 3, 3)),
                dN_e=z((m, 3, 3)), dF_dd0=z((m, 3)), d0_part=z((m, 2)),
                J_pred=z((m, 3, 7)), d_qddot=e((m, 7, W.NX + W.NU)),
                dF_next=e((m, 3, W.NX + W.NU)), J_q=e((m + 1, 6, 7, 7)),
                bias_x=e((m, 6, 14)), J=e((m + 1, 6, 7)))
            self._ws = ws
        return ws

    def linearize(self, x_trj: np.ndarray, u_trj: np.ndarray,
                  first_knot: int = 0) -> WeldedLinearization:
        """Jacobians of every step (module docstring; the parent's
        contract)."""
        x_trj = np.ascontiguousarray(L.check(x_trj, W.NX, "x_trj"))
        u_trj = np.ascontiguousarray(L.check(u_trj, W.NU, "u_trj"))
        n = u_trj.shape[0]
        if x_trj.shape[0] != n + 1:
            raise ValueError(f"x_trj needs {n + 1} knots for {n} inputs "
                             f"(got {x_trj.shape[0]})")
        pin, model, data = self._pin, self._model, self._data
        D = self._arm_damping
        knots = first_knot + np.arange(n)
        x = x_trj[:n]
        if knots.size and knots[-1] >= self._buf.shape[0]:
            self._allocate_steps(2 * (int(knots[-1]) + 1))
        # Every knot's step terms from the step buffer: the rollout that
        # made the trajectory wrote them (DDP linearizes what it rolled
        # out); knots it did not visit with these states and inputs are
        # stepped here first.
        for i in np.flatnonzero(~self._hits(knots, x, u_trj)):
            self._step_or_nan(x[i], u_trj[i], int(knots[i]))
        rows = self._step_rows
        ws = self._workspace(n)
        terms = WeldedArmTerms(*(getattr(ws.terms, f)[:n]
                                 for f in _TERM_FIELDS))
        terms.J[:] = rows.J[knots]
        terms.p_WE[:] = rows.p_WE[knots]
        terms.R_WT[:] = rows.R_WT[knots]
        terms.qddot[:] = rows.qddot[knots]
        kernels.inverse_from_cholesky(self._buf, knots, terms.M_inv)
        dt = self.dt
        F_next, qddot_next = ws.F_next[:n], ws.qddot_next[:n]
        B, mob, w_pred = ws.B[:n], ws.mob[:n], ws.w_pred[:n]
        dF_dy, S_inv_phi, keep = ws.dF_dy[:n], ws.S_inv_phi[:n], ws.keep[:n]
        N_k, N_e, dN_k, dN_e = ws.N_k[:n], ws.N_e[:n], ws.dN_k[:n], \
            ws.dN_e[:n]
        dF_dd0, d0_part = ws.dF_dd0[:n], ws.d0_part[:n]
        curved = self.surface is not None
        if curved:  # the tips at the predicted end postures
            p_pred, J_pred = self.arm.tip_points(
                x[:, :7] + dt * (x[:, 7:14] + dt * terms.qddot))
        else:
            p_pred, J_pred = terms.p_WE, ws.J_pred[:n]
        kernels.contact_stage(terms.M_inv, terms.qddot, terms.J, x,
                              np.ascontiguousarray(self.kappa[knots]), dt,
                              self._normal, self._prm, F_next, qddot_next,
                              B, mob, w_pred, dF_dy, S_inv_phi, keep,
                              self._surf, terms.p_WE, p_pred, N_k, dN_k,
                              N_e, dN_e, dF_dd0, d0_part)
        # RNEA's derivatives at the start and the end accelerations (its
        # velocity derivative does not depend on the acceleration: one
        # copy serves both).
        dtau_dq0, dtau_dq, dtau_dv = ws.dtau_dq0[:n], ws.dtau_dq[:n], \
            ws.dtau_dv[:n]
        rnea = pin.computeRNEADerivatives
        for i in range(n):
            q, v = x[i, :7], x[i, 7:14]
            dtau_dq0[i], dtau_dv[i], _ = rnea(model, data, q, v,
                                              terms.qddot[i])
            dtau_dq[i] = rnea(model, data, q, v, qddot_next[i])[0]
        F_x, F_u = np.empty((n, W.NX, W.NX)), np.empty((n, W.NX, W.NU))
        d_qddot, dF_next = ws.d_qddot[:n], ws.dF_next[:n]
        J_q, bias_x = ws.J_q[:n + 1], ws.bias_x[:n]
        kernels.chain_rule(x, terms.J, terms.M_inv, D, dt, dtau_dq0,
                           dtau_dq, dtau_dv, F_next, qddot_next, B, mob,
                           w_pred, dF_dy, S_inv_phi, keep, F_x, F_u,
                           d_qddot, dF_next, J_q, terms.bias, bias_x,
                           curved, N_k, dN_k, N_e, dN_e, dF_dd0, d0_part,
                           J_pred)
        J = ws.J[:n + 1]
        p_WE, R_WT = self._frames_and_last(terms.J, terms.p_WE, terms.R_WT,
                                           x_trj[n, W.Q], J)
        kernels.jacobian_derivative(J[n], J_q[n])
        kin = Kinematics(p_WE, R_WT, None, None, None, None,
                         np.empty((n + 1, 3, 14)), np.empty((n + 1, 9, 14)),
                         np.empty((n + 1, 6, 14)))
        V_WE = np.empty((n + 1, 6))
        kernels.frame_partials(J, kin.R_WT, J_q,
                               np.ascontiguousarray(x_trj[:, W.V]), V_WE,
                               kin.p_WE_x, kin.R_WT_x, kin.V_WE_x)
        kin.w_WT, kin.v_WE = V_WE[:, :3], V_WE[:, 3:]
        kin.p_prev, kin.R_prev = kin.p_WE, kin.R_WT
        x_next = np.empty((n, W.NX))
        x_next[:, W.V] = x[:, W.V] + dt * qddot_next
        x_next[:, W.Q] = x[:, W.Q] + dt * x_next[:, W.V]
        x_next[:, W.F] = F_next
        wrench, dW = np.empty((n, 6)), np.empty((n, 6, W.NX + W.NU))
        kernels.wrench_partials(terms.R_WT, kin.R_WT_x[:n], terms.J,
                                J_q[:n], x, qddot_next, d_qddot, terms.bias,
                                bias_x, F_next, dF_next,
                                self._tool_consts, wrench, dW)
        return WeldedLinearization(F_x, F_u, x_next, kin, wrench,
                                   dW[:, :, :W.NX], dW[:, :, W.NX:])


def _warm_up(dynamics: CompiledWeldedDynamics) -> None:
    """Compile (first run) or load (numba's cache) every kernel a plan
    calls, once per process, with the argument types of real calls (a
    step, a linearization, the wrench, DDP's passes and the judge's
    Gram at a dummy state), so that no solve's time includes it; says
    so on stderr when it took long (the first run: ~30 s)."""
    global _WARM
    if _WARM:
        return
    _WARM = True
    start = time.perf_counter()
    from drake_softcto.solvers.ddp import DDPSolver, QuadraticModel
    from drake_softcto.solvers.kkt import _gram

    # Two steps: views of the step buffer over more than one knot are
    # not contiguous, and numba compiles that layout apart.
    x = np.zeros((3, W.NX))
    x[:, W.Q] = (0.0, 0.6, 0.0, -1.3, 0.0, 1.2, 0.0)
    x[:, W.F] = (0.0, 0.0, 5.0)
    u = np.tile(dynamics.quasi_static_input(x[0]), (2, 1))
    x = dynamics.rollout(x[0], u)
    dynamics.kinematics_and_wrench(x, u)
    dynamics.linearize(x, u)  # from the step cache
    dynamics.forget_steps()
    lin = dynamics.linearize(x, u)  # from scratch
    dynamics.rollout_closed_loop(x[0], u, x, np.zeros((2, W.NU, W.NX)),
                                 (np.full(W.NU, -1e3), np.full(W.NU, 1e3)))
    eye_x = np.tile(np.eye(W.NX), (3, 1, 1))
    model = QuadraticModel(lin.F_x, lin.F_u, np.zeros((3, W.NX)),
                           np.zeros((2, W.NU)), eye_x,
                           np.tile(np.eye(W.NU), (2, 1, 1)),
                           np.zeros((2, W.NU, W.NX)))
    solver = DDPSolver(SimpleNamespace(nx=W.NX, nu=W.NU))
    solver.backward_pass(model)
    solver.bounds = (np.full(W.NU, -1.0), np.full(W.NU, 1.0))
    solver.backward_pass(model, u_bar=np.zeros((2, W.NU)))
    _gram(model, np.zeros((3, W.NX, 2)), np.zeros((2, W.NU, 2)),
          1e-9 * np.eye(W.NU))
    dynamics.forget_steps()
    from drake_softcto.problem import constraints, cost_kernels

    cost_kernels.warm_up()
    constraints.warm_up()
    elapsed = time.perf_counter() - start
    if elapsed > 5.0:
        print(f"drake_softcto: compiled the per-knot core in "
              f"{elapsed:.0f} s (first run; cached for later runs)",
              file=sys.stderr, flush=True)
