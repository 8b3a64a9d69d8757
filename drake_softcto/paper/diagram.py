"""The paper's robot-tool-contact model as a Drake Diagram.

:func:`make_dynamics_diagram` builds (one function, returns the diagram)::

      W_u ──┬──────────────────────────► ToolDynamics ──p,v,a──► HertzContact
            │                               ▲  (12 states)          (3 states)
            └► FlangeWrenchToSpatialForce    └──────── F_C_W ◄───────┘
                     │ (-W_u at the flange)
      tau_u ───► MultibodyPlant (arm alone, continuous, 14 states)
      kappa, kappa_rate ─────────────────────────────► HertzContact

Its continuous state is ``x`` in the layout of
:mod:`drake_softcto.paper.layout` (plant, tool, contact in that
order) and its exported inputs are ``W_u``, ``tau_u``, ``kappa`` and
``kappa_rate``. Joint torques enter through the plant's
``applied_generalized_force`` port (the actuation port is fixed at zero,
so the effort limits are not silently applied). The diagram converts to
AutoDiffXd; :class:`NaiveAutoDiffStep` uses that for the reference
derivatives of the discrete step.
"""

from __future__ import annotations

import numpy as np
from pydrake.autodiffutils import AutoDiffXd, ExtractGradient
from pydrake.common.value import AbstractValue
from pydrake.multibody.math import SpatialForce_
from pydrake.multibody.plant import ExternallyAppliedSpatialForce_
from pydrake.systems.framework import DiagramBuilder, LeafSystem_
from pydrake.systems.primitives import ConstantVectorSource
from pydrake.systems.scalar_conversion import TemplateSystem

from drake_softcto.autodiff import ops
from drake_softcto.autodiff.ops import SCALAR_TYPES
from drake_softcto.contact.contact_system import HertzContact
from drake_softcto.contact.force_model import ContactParameters
from drake_softcto.paper import layout as L
from drake_softcto.robot.models import RobotModel
from drake_softcto.robot.tool import ToolParameters
from drake_softcto.robot.tool_dynamics import (
    ToolInertia,
    rpy_accelerations,
    tool_accelerations,
    tool_kinematics,
)


@TemplateSystem.define("ToolDynamics_", T_list=SCALAR_TYPES)
def ToolDynamics_(T):

    class Impl(LeafSystem_[T]):
        """The free tool (paper Sec. IV-A, :mod:`..tool_dynamics`).

        State ``[p_E, rpy, v_E, rpy_dot]`` (12). Inputs ``W_u`` (6, flange
        wrench at the tool base, world) and ``F_C_W`` (3, contact force at
        the tip). Outputs the tip kinematics ``p_WC``, ``v_WC`` (state
        only) and ``a_WC`` (depends on the inputs), and ``X_WT`` as
        ``[p_WT; rpy]`` (6) for visualization.
        """

        def _construct(self, tool: ToolParameters, converter=None):
            LeafSystem_[T].__init__(self, converter)
            self._tool = tool
            self._inertia = ToolInertia.from_parameters(tool)
            self.DeclareContinuousState(12)
            self._W_port = self.DeclareVectorInputPort("W_u", 6)
            self._F_port = self.DeclareVectorInputPort("F_C_W", 3)
            state = {self.xc_ticket()}
            self.DeclareVectorOutputPort(
                "p_WC", 3, lambda c, o: o.SetFromVector(self._x(c)[0:3]),
                prerequisites_of_calc=state)
            self.DeclareVectorOutputPort(
                "v_WC", 3, lambda c, o: o.SetFromVector(self._x(c)[6:9]),
                prerequisites_of_calc=state)
            self.DeclareVectorOutputPort("a_WC", 3, self._calc_a)
            self.DeclareVectorOutputPort(
                "X_WT", 6, self._calc_pose, prerequisites_of_calc=state)

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other._tool, converter=converter)

        def _x(self, context):
            return context.get_continuous_state_vector().CopyToVector()

        def _accelerations(self, context):
            x = self._x(context)
            W = self._W_port.Eval(context)
            F = self._F_port.Eval(context)
            rpy = ops.as_vec3(x[3:6])
            kin = tool_kinematics(rpy, ops.as_vec3(x[9:12]), self._inertia)
            a_E, w_dot = tool_accelerations(
                kin, self._inertia, ops.as_vec3(W[0:3]),
                ops.as_vec3(W[3:6]), ops.as_vec3(F))
            return a_E, rpy_accelerations(rpy, kin, w_dot)

        def _calc_a(self, context, output):
            output.SetFromVector(ops.stack(self._accelerations(context)[0]))

        def _calc_pose(self, context, output):
            x = self._x(context)
            kin = tool_kinematics(ops.as_vec3(x[3:6]), (0.0, 0.0, 0.0),
                                  self._inertia)
            p_WT = ops.sub(ops.as_vec3(x[0:3]),
                           ops.matvec(kin.R, self._inertia.p_TE))
            output.SetFromVector(np.concatenate([ops.stack(p_WT), x[3:6]]))

        def DoCalcTimeDerivatives(self, context, derivatives):
            x = self._x(context)
            a_E, rpy_ddot = self._accelerations(context)
            derivatives.get_mutable_vector().SetFromVector(np.concatenate(
                [x[6:12], ops.stack(a_E), ops.stack(rpy_ddot)]))

    return Impl


ToolDynamics = ToolDynamics_[None]


@TemplateSystem.define("FlangeWrenchToSpatialForce_", T_list=SCALAR_TYPES)
def FlangeWrenchToSpatialForce_(T):

    class Impl(LeafSystem_[T]):
        """``W_u`` (6) -> ``[ExternallyAppliedSpatialForce]`` of ``-W_u``.

        The tool pushes back on the arm's flange body at the tool base.
        """

        def _construct(self, body_index, p_BoB_B, converter=None):
            LeafSystem_[T].__init__(self, converter)
            self._body_index = body_index
            self._p_BoB_B = np.asarray(p_BoB_B, dtype=float)
            self.DeclareVectorInputPort("W_u", 6)
            self.DeclareAbstractOutputPort(
                "spatial_forces",
                lambda: AbstractValue.Make(
                    [ExternallyAppliedSpatialForce_[T]()]),
                self._calc)

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other._body_index, other._p_BoB_B,
                            converter=converter)

        def _calc(self, context, output):
            W = self.get_input_port(0).Eval(context)
            force = ExternallyAppliedSpatialForce_[T]()
            force.body_index = self._body_index
            force.p_BoBq_B = self._p_BoB_B
            force.F_Bq_W = SpatialForce_[T](-W[0:3], -W[3:6])
            output.set_value([force])

    return Impl


FlangeWrenchToSpatialForce = FlangeWrenchToSpatialForce_[None]


def make_dynamics_diagram(robot: RobotModel, contact: ContactParameters,
                          surface_point_W=(0.0, 0.0, 0.0)):
    """The 29-state continuous model as a Diagram (module docstring).

    ``robot`` must be the arm alone (:func:`~..models.make_arm_plant`),
    already finalized; the diagram takes ownership of its plant, so pass a
    fresh model.
    """
    plant = robot.plant
    builder = DiagramBuilder()
    builder.AddSystem(plant)
    plant.set_name("plant")
    tool = builder.AddSystem(ToolDynamics(robot.tool))
    tool.set_name("tool")
    contact_system = builder.AddSystem(
        HertzContact(contact, surface_point_W=surface_point_W))
    contact_system.set_name("contact")
    adapter = builder.AddSystem(FlangeWrenchToSpatialForce(
        robot.flange_body.index(),
        robot.flange_frame.GetFixedPoseInBodyFrame().translation()))
    zero = builder.AddSystem(ConstantVectorSource(np.zeros(7)))
    builder.Connect(zero.get_output_port(),
                    plant.get_actuation_input_port(robot.iiwa))
    builder.Connect(adapter.get_output_port(0),
                    plant.get_applied_spatial_force_input_port())
    for name in ("p_WC", "v_WC", "a_WC"):
        builder.Connect(tool.GetOutputPort(name),
                        contact_system.GetInputPort(name))
    builder.Connect(contact_system.get_force_output_port(),
                    tool.GetInputPort("F_C_W"))
    builder.ExportInput(tool.GetInputPort("W_u"), "W_u")
    builder.ConnectInput("W_u", adapter.get_input_port(0))
    builder.ExportInput(plant.get_applied_generalized_force_input_port(),
                        "tau_u")
    builder.ExportInput(contact_system.GetInputPort("kappa"), "kappa")
    builder.ExportInput(contact_system.GetInputPort("kappa_rate"),
                        "kappa_rate")
    builder.ExportOutput(contact_system.get_force_output_port(), "F_C_W")
    builder.ExportOutput(tool.GetOutputPort("X_WT"), "X_WT")
    builder.ExportOutput(plant.get_state_output_port(), "arm_state")
    diagram = builder.Build()
    diagram.set_name("softcto_dynamics")
    return diagram


class NaiveAutoDiffStep:
    """Reference Jacobians of the discrete step by plain AutoDiffXd.

    Per knot, one ``EvalTimeDerivatives`` of the AutoDiffXd dynamics
    diagram with the 29 states and 13 inputs all seeded (42 derivatives)
    gives ``qddot`` of the arm; the discrete step is then completed with
    AutoDiffXd scalars (:meth:`DiscreteDynamics.step_autodiff`). No
    structure is exploited: this is what the fast path is measured
    against.
    """

    def __init__(self, dynamics):
        from drake_softcto.robot.models import make_arm_plant

        self._dynamics = dynamics
        robot = make_arm_plant(dynamics.robot.tool)
        diagram = make_dynamics_diagram(robot, dynamics.contact)
        self.diagram = diagram.ToAutoDiffXd()
        self._contexts = [self.diagram.CreateDefaultContext()
                          for _ in range(dynamics.horizon + 1)]
        self._ports = {name: self.diagram.GetInputPort(name)
                       for name in ("W_u", "tau_u", "kappa", "kappa_rate")}

    def jacobian(self, x: np.ndarray, u: np.ndarray, knot: int
                 ) -> np.ndarray:
        from drake_softcto.paper.dynamics import seed_autodiff

        x_ad, u_ad = seed_autodiff(x, u)
        context = self._contexts[knot]
        context.SetContinuousState(x_ad)
        self._ports["W_u"].FixValue(context, u_ad[L.W_U])
        self._ports["tau_u"].FixValue(context, u_ad[L.TAU_U])
        dyn = self._dynamics
        self._ports["kappa"].FixValue(
            context, np.array([AutoDiffXd(dyn.kappa[knot])]))
        self._ports["kappa_rate"].FixValue(
            context, np.array([AutoDiffXd(dyn.kappa_rate[knot])]))
        xdot = self.diagram.EvalTimeDerivatives(context).CopyToVector()
        x_next = dyn.step_autodiff(x_ad, u_ad, knot, xdot[L.V])
        return ExtractGradient(x_next)
