"""Loading the iiwa14, the tool and the soft pad into a MultibodyPlant.

The iiwa14 (LBR R820) comes from Drake's model library through the model
directives in ``models/iiwa14_arm.dmd.yaml``
(``package://drake_models/iiwa_description/urdf/iiwa14_no_collision.urdf``
welded to the world). The tool and pad SDFs are generated from their
parameters (``models/tool.sdf`` and ``models/pad.sdf`` are the default
instances) so that ``tool.radius`` or the pad's material can be changed
from a config without editing files.

Drake downloads its model library (package ``drake_models``) into a
per-user cache on first use. On a machine without internet, point
:data:`DRAKE_MODELS_ENV` (``SOFTCTO_DRAKE_MODELS``) at a local copy of
the library (a folder with its ``package.xml`` and
``iiwa_description/``): every parser of this package then replaces the
remote package in its ``PackageMap`` by that folder, which works with
``DRAKE_ALLOW_NETWORK=none``. When the library can be had neither way,
loading raises :class:`ModelLibraryError` (one line saying what to do;
the CLI exits with status 3).

Two loaders:

* :func:`make_arm_plant`: the arm alone, the paper's decoupled model (the
  tool is a separate rigid body in the dynamics, so its mass must not be
  in this plant). Massless frames ``tool_base`` (T) and ``tool_tip`` (E)
  are attached to the flange for forward kinematics.
* :func:`make_welded_plant`: the arm with the tool welded at its flange,
  the tool's mass and inertia part of the arm (the welded model's
  dynamics, no geometry);
* :func:`add_arm_with_tool`: the arm with the tool welded at its flange and,
  optionally, the pad (simulation and visualization).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import (
    LoadModelDirectives,
    PackageMap,
    Parser,
    ProcessModelDirectives,
)
from pydrake.multibody.plant import (
    AddMultibodyPlantSceneGraph,
    ContactModel,
    MultibodyPlant,
)
from pydrake.multibody.tree import FixedOffsetFrame, Frame, ModelInstanceIndex
from pydrake.systems.framework import DiagramBuilder

from drake_softcto.robot.tool import X_FT, ToolParameters
from drake_softcto.validation import (
    require_finite,
    require_finite_positive,
    require_nonnegative,
)

#: Name of the iiwa model instance and of its flange frame.
IIWA_NAME = "iiwa"
FLANGE_FRAME = "iiwa_link_ee_kuka"


def models_directory() -> Path:
    """The installed ``models/`` folder (SDF, directives, package.xml)."""
    return Path(str(resources.files("drake_softcto.models")))


#: Environment variable naming a local copy of Drake's model library.
DRAKE_MODELS_ENV = "SOFTCTO_DRAKE_MODELS"


class ModelLibraryError(RuntimeError):
    """Drake's model library (``drake_models``) cannot be had."""


_NO_LIBRARY = (
    "Drake's model library (drake_models, which holds the iiwa14) could "
    "not be downloaded or found in Drake's cache; on a machine without "
    f"internet set {DRAKE_MODELS_ENV} to a local copy of it (see the "
    "README, 'Offline use')")


def use_local_model_library(package_map: PackageMap) -> PackageMap:
    """Point ``drake_models`` at :data:`DRAKE_MODELS_ENV`, if set
    (module docstring); returns the map."""
    local = os.environ.get(DRAKE_MODELS_ENV)
    if not local:
        return package_map
    path = Path(local).expanduser()
    if not (path / "package.xml").is_file() or not (
            path / "iiwa_description").is_dir():
        raise ModelLibraryError(
            f"{DRAKE_MODELS_ENV}={local} is not a copy of Drake's model "
            "library (needs package.xml and iiwa_description/ in it)")
    if package_map.Contains("drake_models"):
        package_map.Remove("drake_models")
    package_map.Add("drake_models", str(path.resolve()))
    return package_map


def make_parser(plant: MultibodyPlant) -> Parser:
    """A parser that also resolves ``package://drake_softcto/...``, and
    ``drake_models`` from :data:`DRAKE_MODELS_ENV` when set.

    With ``DRAKE_ALLOW_NETWORK=none`` and an empty cache, Drake's default
    ``PackageMap`` refuses to be built (its remote ``drake_models`` has
    no file to fall back on); with a local copy named, the variable is
    lifted for the constructor only, and the remote package is replaced
    before anything could be fetched.
    """
    if os.environ.get(DRAKE_MODELS_ENV) and "DRAKE_ALLOW_NETWORK" in (
            os.environ):
        saved = os.environ.pop("DRAKE_ALLOW_NETWORK")
        try:
            parser = Parser(plant)
        finally:
            os.environ["DRAKE_ALLOW_NETWORK"] = saved
    else:
        try:
            parser = Parser(plant)
        except RuntimeError as error:
            if "drake_models" not in str(error):
                raise
            raise ModelLibraryError(_NO_LIBRARY) from None
    package_map = parser.package_map()
    if not package_map.Contains("drake_softcto"):
        package_map.Add("drake_softcto", str(models_directory()))
    use_local_model_library(package_map)
    return parser


@dataclass(frozen=True)
class PadParameters:
    """The soft pad: a slab whose top surface is horizontal.

    Attributes:
        center_xy: pad centre in world [m].
        surface_height: z of the undeformed top surface [m].
        size_xy: horizontal size [m].
        thickness: slab thickness [m].
        hydroelastic_modulus: Drake compliant-hydroelastic modulus [Pa]
            (used only by the validation station).
        hunt_crossley_dissipation: Drake's Hunt–Crossley dissipation [s/m].
        friction_coefficient: Coulomb friction of the pad surface.
    """

    center_xy: tuple[float, float] = (0.55, 0.0)
    surface_height: float = 0.10
    size_xy: tuple[float, float] = (0.30, 0.30)
    thickness: float = 0.06
    hydroelastic_modulus: float = 2.0e5
    hunt_crossley_dissipation: float = 5.0
    friction_coefficient: float = 0.45
    #: A curved surface in place of the slab (:class:`~drake_softcto.
    #: contact.surfaces.Surface`; None: the slab).
    surface: object = None

    def __post_init__(self) -> None:
        require_finite("pad.center_xy", np.asarray(self.center_xy))
        require_finite("pad.surface_height", self.surface_height)
        require_finite_positive("pad.size_xy", np.asarray(self.size_xy))
        require_finite_positive("pad.thickness", self.thickness)
        require_finite_positive("pad.hydroelastic_modulus",
                                self.hydroelastic_modulus)
        require_nonnegative("pad.hunt_crossley_dissipation",
                            self.hunt_crossley_dissipation)
        require_nonnegative("pad.friction_coefficient",
                            self.friction_coefficient)

    @property
    def p_WS(self) -> np.ndarray:
        """A point on the undeformed top surface (its centre)."""
        return np.array([self.center_xy[0], self.center_xy[1],
                         self.surface_height])


def tool_sdf(tool: ToolParameters, friction_coefficient: float = 0.45,
             hunt_crossley_dissipation: float = 5.0) -> str:
    """SDF text of the tool; the sphere is rigid-hydroelastic."""
    centre = tool.p_TS[2]
    shaft_length = -centre - tool.radius
    mount_thickness = 0.01
    return f"""<?xml version="1.0"?>
<!-- Generated by drake_softcto.robot.models.tool_sdf; frame T at the tool
     base (flange face), z away from the tip; see drake_softcto/robot/tool.py
-->
<sdf version="1.7" xmlns:drake="http://drake.mit.edu">
  <model name="softcto_tool">
    <link name="tool_body">
      <inertial>
        <pose>0 0 {-tool.com_offset:.6g} 0 0 0</pose>
        <mass>{tool.mass:.6g}</mass>
        <inertia>
          <ixx>{tool.inertia_transverse:.6g}</ixx>
          <iyy>{tool.inertia_transverse:.6g}</iyy>
          <izz>{tool.inertia_axial:.6g}</izz>
          <ixy>0</ixy><ixz>0</ixz><iyz>0</iyz>
        </inertia>
      </inertial>
      <visual name="mount">
        <pose>0 0 {-mount_thickness / 2:.6g} 0 0 0</pose>
        <geometry><cylinder><radius>0.04</radius>
          <length>{mount_thickness:.6g}</length></cylinder></geometry>
        <material><diffuse>0.3 0.3 0.35 1</diffuse></material>
      </visual>
      <visual name="shaft">
        <pose>0 0 {-shaft_length / 2:.6g} 0 0 0</pose>
        <geometry><cylinder><radius>0.01</radius>
          <length>{shaft_length:.6g}</length></cylinder></geometry>
        <material><diffuse>0.7 0.7 0.72 1</diffuse></material>
      </visual>
      <visual name="sphere">
        <pose>0 0 {centre:.6g} 0 0 0</pose>
        <geometry><sphere><radius>{tool.radius:.6g}</radius></sphere>
        </geometry>
        <material><diffuse>0.95 0.55 0.15 1</diffuse></material>
      </visual>
      <collision name="sphere">
        <pose>0 0 {centre:.6g} 0 0 0</pose>
        <geometry><sphere><radius>{tool.radius:.6g}</radius></sphere>
        </geometry>
        <drake:proximity_properties>
          <drake:rigid_hydroelastic/>
          <drake:mesh_resolution_hint>{tool.radius / 8:.6g}
          </drake:mesh_resolution_hint>
          <drake:mu_dynamic>{friction_coefficient:.6g}</drake:mu_dynamic>
          <drake:mu_static>{friction_coefficient:.6g}</drake:mu_static>
          <drake:hunt_crossley_dissipation>{hunt_crossley_dissipation:.6g}
          </drake:hunt_crossley_dissipation>
        </drake:proximity_properties>
      </collision>
    </link>
    <frame name="tool_base" attached_to="tool_body">
      <pose relative_to="tool_body">0 0 0 0 0 0</pose>
    </frame>
    <frame name="tool_tip" attached_to="tool_body">
      <pose relative_to="tool_body">0 0 {-tool.tip_offset:.6g} 0 0 0</pose>
    </frame>
  </model>
</sdf>
"""


def _curved_pad_geometry(pad: PadParameters) -> tuple[str, str, float,
                                                      float]:
    """``(pose, geometry, modulus, resolution)`` of a curved pad: a
    sphere, or a cylinder along the surface's axis as long as the pad's
    larger side. Drake's pressure field in a compliant sphere or cylinder
    grows linearly from the surface to the centre (the axis), so the
    modulus is scaled by ``R / (thickness / 2)`` to keep the slab's
    pressure gradient ``E_h / (thickness / 2)`` at the surface: the same
    material on every surface. The mesh resolution ``R / 20`` keeps the
    facets' sagitta under 0.1 mm at R = 0.3 m."""
    from pydrake.common.eigen_geometry import AngleAxis
    from pydrake.math import RollPitchYaw, RotationMatrix

    surface = pad.surface
    R = surface.radius
    modulus = pad.hydroelastic_modulus * R / (pad.thickness / 2)
    c = surface.center
    if surface.kind == "sphere":
        rpy = (0.0, 0.0, 0.0)
        geometry = f"<sphere><radius>{R:.6g}</radius></sphere>"
    else:
        a = np.asarray(surface.axis)
        z = np.array([0.0, 0.0, 1.0])
        k = np.cross(z, a)
        angle = float(np.arctan2(np.linalg.norm(k), z @ a))
        axis = k / np.linalg.norm(k) if np.linalg.norm(k) > 0 else z
        rpy = RollPitchYaw(RotationMatrix(AngleAxis(angle, axis))).vector()
        length = max(pad.size_xy)
        geometry = (f"<cylinder><radius>{R:.6g}</radius>"
                    f"<length>{length:.6g}</length></cylinder>")
    pose = (f"{c[0]:.9g} {c[1]:.9g} {c[2]:.9g} {rpy[0]:.9g} {rpy[1]:.9g} "
            f"{rpy[2]:.9g}")
    return pose, geometry, modulus, R / 20.0


def pad_sdf(pad: PadParameters) -> str:
    """SDF text of the pad: a compliant-hydroelastic box welded to world
    (or, with ``pad.surface``, a compliant sphere or cylinder,
    :func:`_curved_pad_geometry`)."""
    sx, sy = pad.size_xy
    cx, cy = pad.center_xy
    cz = pad.surface_height - pad.thickness / 2
    mass = 1070.0 * sx * sy * pad.thickness  # silicone, 1.07 g/cm^3
    if pad.surface is not None:
        pose, geometry, modulus, resolution = _curved_pad_geometry(pad)
        return _PAD_SDF.format(
            note=f"a compliant {pad.surface.kind} of radius "
                 f"{pad.surface.radius:g} m", mass=mass, pose=pose,
            geometry=geometry, modulus=f"{modulus:.6g}",
            resolution=f"{resolution:.6g}",
            dissipation=f"{pad.hunt_crossley_dissipation:.6g}",
            mu=f"{pad.friction_coefficient:.6g}")
    return f"""<?xml version="1.0"?>
<!-- Generated by drake_softcto.robot.models.pad_sdf: the soft pad (EcoFlex
     stand-in), top surface at z = {pad.surface_height:g} m. -->
<sdf version="1.7" xmlns:drake="http://drake.mit.edu">
  <model name="softcto_pad">
    <link name="pad">
      <!-- Geometry poses, not a link pose: the link is welded to world at
           the identity, which would override a link pose. -->
      <inertial><mass>{mass:.6g}</mass></inertial>
      <visual name="pad">
        <pose>{cx:.6g} {cy:.6g} {cz:.6g} 0 0 0</pose>
        <geometry><box><size>{sx:.6g} {sy:.6g} {pad.thickness:.6g}</size>
        </box></geometry>
        <material><diffuse>0.55 0.75 0.95 0.8</diffuse></material>
      </visual>
      <collision name="pad">
        <pose>{cx:.6g} {cy:.6g} {cz:.6g} 0 0 0</pose>
        <geometry><box><size>{sx:.6g} {sy:.6g} {pad.thickness:.6g}</size>
        </box></geometry>
        <drake:proximity_properties>
          <drake:compliant_hydroelastic/>
          <drake:hydroelastic_modulus>{pad.hydroelastic_modulus:.6g}
          </drake:hydroelastic_modulus>
          <drake:mesh_resolution_hint>{pad.thickness / 6:.6g}
          </drake:mesh_resolution_hint>
          <drake:hunt_crossley_dissipation>{pad.hunt_crossley_dissipation:.6g}
          </drake:hunt_crossley_dissipation>
          <drake:mu_dynamic>{pad.friction_coefficient:.6g}</drake:mu_dynamic>
          <drake:mu_static>{pad.friction_coefficient:.6g}</drake:mu_static>
        </drake:proximity_properties>
      </collision>
    </link>
  </model>
</sdf>
"""


_PAD_SDF = """<?xml version="1.0"?>
<!-- Generated by drake_softcto.robot.models.pad_sdf: the soft pad (EcoFlex
     stand-in), {note}. -->
<sdf version="1.7" xmlns:drake="http://drake.mit.edu">
  <model name="softcto_pad">
    <link name="pad">
      <inertial><mass>{mass:.6g}</mass></inertial>
      <visual name="pad">
        <pose>{pose}</pose>
        <geometry>{geometry}</geometry>
        <material><diffuse>0.55 0.75 0.95 0.8</diffuse></material>
      </visual>
      <collision name="pad">
        <pose>{pose}</pose>
        <geometry>{geometry}</geometry>
        <drake:proximity_properties>
          <drake:compliant_hydroelastic/>
          <drake:hydroelastic_modulus>{modulus}</drake:hydroelastic_modulus>
          <drake:mesh_resolution_hint>{resolution}
          </drake:mesh_resolution_hint>
          <drake:hunt_crossley_dissipation>{dissipation}
          </drake:hunt_crossley_dissipation>
          <drake:mu_dynamic>{mu}</drake:mu_dynamic>
          <drake:mu_static>{mu}</drake:mu_static>
        </drake:proximity_properties>
      </collision>
    </link>
  </model>
</sdf>
"""


@dataclass
class RobotModel:
    """A finalized plant with the frames users need.

    Attributes:
        plant: the MultibodyPlant (finalized).
        iiwa: the arm's model instance.
        flange_frame: F (``iiwa_link_ee_kuka``).
        tool_frame: T (tool base; a massless frame on the flange for the arm
            alone, the tool body's frame when welded).
        tip_frame: E (the contact point, fixed in T).
        tool: the tool parameters.
        tool_instance: the tool's model instance, if welded.
        pad_instance: the pad's model instance, if added.
        scene_graph: the SceneGraph, if built with one.
    """

    plant: MultibodyPlant
    iiwa: ModelInstanceIndex
    flange_frame: Frame
    tool_frame: Frame
    tip_frame: Frame
    tool: ToolParameters
    tool_instance: ModelInstanceIndex | None = None
    pad_instance: ModelInstanceIndex | None = None
    scene_graph: object | None = field(default=None, repr=False)

    @property
    def flange_body(self):
        """The body that carries the flange frame (the wrench acts on it)."""
        return self.flange_frame.body()


def add_iiwa(plant: MultibodyPlant, parser: Parser) -> ModelInstanceIndex:
    """Add the iiwa14 through ``models/iiwa14_arm.dmd.yaml``."""
    directives = LoadModelDirectives(
        str(models_directory() / "iiwa14_arm.dmd.yaml"))
    try:
        added = ProcessModelDirectives(directives, plant, parser)
    except RuntimeError as error:
        if "drake_models" not in str(error):
            raise
        raise ModelLibraryError(_NO_LIBRARY) from None
    for info in added:
        if info.model_name == IIWA_NAME:
            return info.model_instance
    raise RuntimeError("the directives did not add the iiwa model")


def make_arm_plant(tool: ToolParameters | None = None,
                   time_step: float = 0.0) -> RobotModel:
    """The arm alone (decoupled model), finalized, with T and E frames."""
    tool = tool or ToolParameters()
    plant = MultibodyPlant(time_step)
    iiwa = add_iiwa(plant, make_parser(plant))
    flange = plant.GetFrameByName(FLANGE_FRAME, iiwa)
    tool_frame = plant.AddFrame(FixedOffsetFrame("tool_base", flange, X_FT))
    tip_frame = plant.AddFrame(FixedOffsetFrame(
        "tool_tip", tool_frame, RigidTransform(tool.p_TE)))
    plant.Finalize()
    return RobotModel(plant, iiwa, flange, tool_frame, tip_frame, tool)


def make_welded_plant(tool: ToolParameters | None = None) -> RobotModel:
    """The arm with the tool welded at the flange (continuous, finalized).

    The tool's body comes from the same SDF as the simulation's
    (:func:`tool_sdf`, so its inertia is identical); no SceneGraph is
    registered, so its geometry is ignored.
    """
    tool = tool or ToolParameters()
    plant = MultibodyPlant(0.0)
    parser = make_parser(plant)
    iiwa = add_iiwa(plant, parser)
    (tool_instance,) = parser.AddModelsFromString(tool_sdf(tool), "sdf")
    flange = plant.GetFrameByName(FLANGE_FRAME, iiwa)
    tool_frame = plant.GetFrameByName("tool_base", tool_instance)
    plant.WeldFrames(flange, tool_frame, X_FT)
    plant.Finalize()
    return RobotModel(plant, iiwa, flange, tool_frame,
                      plant.GetFrameByName("tool_tip", tool_instance), tool,
                      tool_instance)


def add_arm_with_tool(builder: DiagramBuilder,
                      tool: ToolParameters | None = None,
                      pad: PadParameters | None = None,
                      time_step: float = 1e-3,
                      finalize: bool = True) -> RobotModel:
    """Arm + welded tool (+ pad) in a plant/scene-graph pair of ``builder``.

    The plant uses the hydroelastic-with-fallback contact model when a pad
    is added. Set ``finalize=False`` to add more before finalizing.
    """
    tool = tool or ToolParameters()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step)
    parser = make_parser(plant)
    iiwa = add_iiwa(plant, parser)
    friction = pad.friction_coefficient if pad else 0.45
    dissipation = pad.hunt_crossley_dissipation if pad else 5.0
    (tool_instance,) = parser.AddModelsFromString(
        tool_sdf(tool, friction, dissipation), "sdf")
    flange = plant.GetFrameByName(FLANGE_FRAME, iiwa)
    tool_frame = plant.GetFrameByName("tool_base", tool_instance)
    plant.WeldFrames(flange, tool_frame, X_FT)
    pad_instance = None
    if pad is not None:
        (pad_instance,) = parser.AddModelsFromString(pad_sdf(pad), "sdf")
        plant.WeldFrames(plant.world_frame(),
                         plant.GetFrameByName("pad", pad_instance))
        plant.set_contact_model(ContactModel.kHydroelasticWithFallback)
    if finalize:
        plant.Finalize()
    return RobotModel(plant, iiwa, flange, tool_frame,
                      plant.GetFrameByName("tool_tip", tool_instance), tool,
                      tool_instance, pad_instance, scene_graph)


def joint_limits(plant: MultibodyPlant, iiwa: ModelInstanceIndex) -> dict:
    """Position, velocity and effort limits of the arm's joints.

    Returns a dict of arrays ``position_lower``, ``position_upper``,
    ``velocity``, ``effort`` (length 7) read from the model.
    """
    joints = [plant.get_joint(i) for i in plant.GetJointIndices(iiwa)]
    joints = [j for j in joints if j.num_velocities() == 1]
    effort = np.array([plant.get_joint_actuator(i).effort_limit()
                       for i in plant.GetJointActuatorIndices(iiwa)])
    return {
        "position_lower": np.array([j.position_lower_limits()[0]
                                    for j in joints]),
        "position_upper": np.array([j.position_upper_limits()[0]
                                    for j in joints]),
        "velocity": np.array([j.velocity_upper_limits()[0] for j in joints]),
        "effort": effort,
    }
