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
import os
from pathlib import Path

import numpy as np
from pydrake.geometry import (
    Cylinder,
    Meshcat,
    MeshcatAnimation,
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
#: Repetitions of a recording's loop (about "forever" at seconds each).
REPETITIONS = 100_000
#: The force arrows, named in Meshcat's scene tree (their labels there).
_ARROW = "/softcto/contact force [1 cm per N]/measured or planned"
_REFERENCE_ARROW = "/softcto/contact force [1 cm per N]/planned (reference)"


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


def frame_camera(meshcat: Meshcat, pad: PadParameters) -> None:
    """The camera in front of and above the pad, looking at its centre
    (the tool works there), from the robot's side."""
    cx, cy = pad.center_xy
    target = np.array([cx, cy, pad.surface_height])
    meshcat.SetCameraPose(target + np.array([0.55, -0.55, 0.45]), target)


def record_playback(meshcat: Meshcat, diagram, robot: RobotModel,
                    times: np.ndarray, q_trj: np.ndarray,
                    desired_path: np.ndarray | None = None,
                    tip_positions: np.ndarray | None = None,
                    forces: np.ndarray | None = None,
                    rate: float = 30.0,
                    reference_forces: tuple | None = None) -> None:
    """Record a joint trajectory and force arrows into ``meshcat``: the
    contact force ``forces`` at ``times`` (red; measured in an execution,
    planned in a plan) and optionally ``reference_forces = (times,
    forces)`` (grey, the plan's, beside a measured one), both from the
    tip, ``FORCE_SCALE`` (1 cm) per newton. The recording loops, from
    when the page has loaded."""
    context = diagram.CreateDefaultContext()
    plant = robot.plant
    plant_context = plant.GetMyMutableContextFromRoot(context)
    if desired_path is not None:
        meshcat.SetLine("/softcto/desired_path",
                        np.asarray(desired_path, dtype=float).T, 3.0,
                        Rgba(0.1, 0.1, 0.1, 1.0))
    if reference_forces is not None:
        meshcat.SetObject(_REFERENCE_ARROW, Cylinder(0.0045, 1.0),
                          Rgba(0.4, 0.4, 0.4, 0.5))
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
        if tip_positions is not None:
            arrows = [(_ARROW, times, forces)]
            if reference_forces is not None:
                arrows.append((_REFERENCE_ARROW, *reference_forces))
            for path, t_values, values in arrows:
                if values is None:
                    continue
                j = min(int(np.searchsorted(t_values, t, side="right")) - 1,
                        len(values) - 1)
                F = np.asarray(values[max(j, 0)], dtype=float)
                meshcat.SetTransform(path, _arrow_pose(tip_positions[i], F),
                                     t)
                # The unit cylinder's long axis is its local z.
                meshcat.SetProperty(path, "scale",
                                    [1.0, 1.0, max(np.linalg.norm(F), 1e-6)
                                     * FORCE_SCALE], t)
            if forces is not None:
                meshcat.SetTransform("/softcto/tip",
                                     RigidTransform(tip_positions[i]), t)
    meshcat.StopRecording()
    recording = meshcat.get_mutable_recording()
    recording.set_loop_mode(MeshcatAnimation.LoopMode.kLoopRepeat)
    # Drake's default is one repetition: the page would play once, often
    # before it has finished loading. Played as soon as it is loaded.
    recording.set_repetitions(REPETITIONS)
    recording.set_autoplay(True)
    meshcat.PublishRecording()


def save_html(meshcat: Meshcat, path: str | Path) -> Path:
    """Write the current scene and recording as self-contained HTML."""
    path = Path(path)
    path.write_text(meshcat.StaticHtml())
    return path


def check_meshcat_allowed() -> None:
    """``ValueError`` (one line, what to do) when ``DRAKE_ALLOW_NETWORK``
    disables Drake's Meshcat, which the HTML recordings need. Meshcat
    serves on this machine only: ``DRAKE_ALLOW_NETWORK=meshcat`` allows it
    and still forbids downloads."""
    value = os.environ.get("DRAKE_ALLOW_NETWORK")
    if value is not None and "meshcat" not in value.split(":"):
        raise ValueError(
            f"--html needs Drake's Meshcat, which DRAKE_ALLOW_NETWORK="
            f"{value} disables; set DRAKE_ALLOW_NETWORK=meshcat (a local "
            "server only, no downloads) or drop --html")


def playback_html(path: str | Path, tool: ToolParameters,
                  pad: PadParameters, times: np.ndarray, q_trj: np.ndarray,
                  desired_path: np.ndarray | None = None,
                  tip_positions: np.ndarray | None = None,
                  forces: np.ndarray | None = None,
                  meshcat: Meshcat | None = None,
                  reference_forces: tuple | None = None) -> Path:
    """One call: visual diagram, recording, HTML file.

    The Meshcat made here serves nothing (the file is the result), so its
    "listening for connections" notice is not printed."""
    if meshcat is None:
        check_meshcat_allowed()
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
    frame_camera(meshcat, pad)
    record_playback(meshcat, diagram, robot, times, q_trj, desired_path,
                    tip_positions, forces, reference_forces=reference_forces)
    return save_html(meshcat, path)
