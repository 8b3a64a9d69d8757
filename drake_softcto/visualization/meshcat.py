"""Meshcat playback of trajectories (Drake's built-in ``Meshcat``).

:func:`make_visual_diagram` builds the visual diagram: the iiwa14 with
the tool welded at its flange and the pad, a ``SceneGraph`` and a
``MeshcatVisualizer`` (separate from the dynamics diagram, which has no
geometry). :func:`record_playback` replays joint trajectories into a
Meshcat recording with the desired path drawn as a line and the contact
force as an arrow at the tool tip; :func:`save_html` writes the
recording as one self-contained HTML file (``Meshcat.StaticHtml``).
Nothing here needs a browser.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
from pydrake.geometry import (
    Cylinder,
    Meshcat,
    MeshcatVisualizer,
    MeshcatVisualizerParams,
    Rgba,
    Role,
    Sphere,
)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import DiagramBuilder

from drake_softcto.robot.models import (
    PadParameters,
    RobotModel,
    add_arm_with_tool,
)
from drake_softcto.robot.tool import ToolParameters

#: Arrow length per newton of contact force [m/N].
FORCE_SCALE = 0.01
_ARROW = "/softcto/force"


def make_visual_diagram(meshcat: Meshcat, tool: ToolParameters,
                        pad: PadParameters):
    """``(diagram, robot)`` of the arm, tool and pad shown in ``meshcat``."""
    builder = DiagramBuilder()
    robot: RobotModel = add_arm_with_tool(builder, tool, pad,
                                          time_step=0.0)
    params = MeshcatVisualizerParams()
    params.role = Role.kIllustration
    params.delete_on_initialization_event = False
    MeshcatVisualizer.AddToBuilder(builder, robot.scene_graph, meshcat,
                                   params)
    return builder.Build(), robot


def _arrow_pose(origin: np.ndarray, vector: np.ndarray) -> RigidTransform:
    """Pose of a unit cylinder (along z) pointing from origin along vector."""
    norm = np.linalg.norm(vector)
    if norm < 1e-12:
        return RigidTransform(origin)
    z = vector / norm
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array(
        [0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    R = RotationMatrix(np.column_stack([x, np.cross(z, x), z]))
    return RigidTransform(R, origin + 0.5 * norm * FORCE_SCALE * z)


def record_playback(meshcat: Meshcat, diagram, robot: RobotModel,
                    times: np.ndarray, q_trj: np.ndarray,
                    desired_path: np.ndarray | None = None,
                    tip_positions: np.ndarray | None = None,
                    forces: np.ndarray | None = None,
                    rate: float = 30.0) -> None:
    """Record a joint trajectory (and force arrows) into ``meshcat``."""
    context = diagram.CreateDefaultContext()
    plant = robot.plant
    plant_context = plant.GetMyMutableContextFromRoot(context)
    if desired_path is not None:
        meshcat.SetLine("/softcto/desired_path",
                        np.asarray(desired_path, dtype=float).T, 3.0,
                        Rgba(0.1, 0.1, 0.1, 1.0))
    if forces is not None:
        meshcat.SetObject(_ARROW, Cylinder(0.003, 1.0),
                          Rgba(0.85, 0.1, 0.1, 1.0))
        meshcat.SetObject("/softcto/tip", Sphere(0.004),
                          Rgba(0.85, 0.1, 0.1, 1.0))
    meshcat.StartRecording(frames_per_second=rate,
                           set_visualizations_while_recording=False)
    sample_times = np.arange(times[0], times[-1] + 1e-9, 1.0 / rate)
    for t in sample_times:
        i = min(int(np.searchsorted(times, t, side="right")) - 1,
                len(times) - 1)
        plant.SetPositions(plant_context, robot.iiwa, q_trj[i])
        context.SetTime(t)
        diagram.ForcedPublish(context)
        if forces is not None and tip_positions is not None:
            F = np.asarray(forces[i], dtype=float)
            meshcat.SetTransform(_ARROW, _arrow_pose(tip_positions[i], F),
                                 t)
            meshcat.SetProperty(_ARROW, "scale",
                                [1.0, max(np.linalg.norm(F), 1e-6)
                                 * FORCE_SCALE, 1.0], t)
            meshcat.SetTransform("/softcto/tip",
                                 RigidTransform(tip_positions[i]), t)
    meshcat.StopRecording()
    meshcat.PublishRecording()


def save_html(meshcat: Meshcat, path: str | Path) -> Path:
    """Write the current scene and recording as self-contained HTML."""
    path = Path(path)
    path.write_text(meshcat.StaticHtml())
    return path


def playback_html(path: str | Path, tool: ToolParameters,
                  pad: PadParameters, times: np.ndarray, q_trj: np.ndarray,
                  desired_path: np.ndarray | None = None,
                  tip_positions: np.ndarray | None = None,
                  forces: np.ndarray | None = None,
                  meshcat: Meshcat | None = None) -> Path:
    """One call: visual diagram, recording, HTML file.

    The Meshcat made here serves nothing (the file is the result), so its
    "listening for connections" notice is not printed."""
    if meshcat is None:
        drake_log = logging.getLogger("drake")
        level = drake_log.level
        drake_log.setLevel(logging.WARNING)
        try:
            meshcat = Meshcat()
        finally:
            drake_log.setLevel(level)
    meshcat.Delete()
    meshcat.DeleteRecording()
    diagram, robot = make_visual_diagram(meshcat, tool, pad)
    record_playback(meshcat, diagram, robot, times, q_trj, desired_path,
                    tip_positions, forces)
    return save_html(meshcat, path)
